"""Running campaigns: reproducibility, resume after a kill, refusals, dask, bad configs."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from penrisk.campaign import CampaignConfigError, ResumeError, load_campaign, run_campaign
from penrisk.campaign.runner import partial_dir

from cf_check import cf_problems
from conftest import FULL, config_with

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "campaigns" / "mml_mars_reference.toml"
N = 19800 if FULL else 2400  # a multiple of the 6 terrains
CHUNK = 400


def _config(tmp_path, samples=N, chunk=CHUNK, extra="", sampler="random", name="small"):
    text = config_with(REFERENCE.read_text(), samples=samples, chunk_size=chunk,
                       sampler=sampler)
    path = tmp_path / f"{name}.toml"
    path.write_text(text + extra)
    return path


def _data(path):
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return {k: ds[k].values.copy() for k in ds.data_vars}, dict(ds.attrs)


def _assert_same(a, b):
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    cfg_path = _config(tmp)
    out = tmp / "ref.nc"
    run_campaign(load_campaign(cfg_path), out, progress=False)
    return cfg_path, out, _data(out)


def test_result_has_units_flags_and_provenance(reference_run):
    _, out, (data, attrs) = reference_run
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sizes["sample"] == N
        for name, var in ds.variables.items():
            # a CF flag carries flag_values instead of units
            assert ("units" in var.attrs or "flag_values" in var.attrs) and \
                "long_name" in var.attrs, name
        for name in ("terrain", "soil_class", "failure_mode", "success", "rock_hit"):
            assert len(ds[name].attrs["flag_values"]) == len(ds[name].attrs["flag_meanings"].split())
        for name in ("impact.v0_mps", "soil.Cms", "depth_m", "payload_peak_g", "nose_peak_g",
                     "crush_mm", "bottomed", "timed_out", "t_stop_s", "exposed_length_m",
                     "rock_hit", "rock_diameter_m", "terrain", "success", "failure_mode"):
            assert name in ds.variables, name
    assert cf_problems(out) == []
    assert attrs["seed"] == 20261212 and attrs["samples"] == N
    assert "[success]" in attrs["config_text"] and len(attrs["config_hash"]) == 64
    assert not partial_dir(out).exists()
    v0 = data["impact.v0_mps"]
    assert v0.min() >= 40.0 and v0.max() <= 60.0
    # Every terrain gets an equal share, interleaved.
    assert np.all(np.bincount(data["terrain"]) == N // 6)


def test_chunk_size_and_threads_do_not_change_the_result(reference_run, tmp_path):
    import numba

    cfg_path, _, (ref, _) = reference_run
    cfg = load_campaign(cfg_path)
    import dataclasses
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        run_campaign(dataclasses.replace(cfg, chunk_size=N // 3 + 7), tmp_path / "a.nc",
                     progress=False)
    finally:
        numba.set_num_threads(n0)
    data, _ = _data(tmp_path / "a.nc")
    _assert_same(ref, data)


def test_growing_samples_keeps_the_first_rows(reference_run, tmp_path):
    cfg_path, _, (ref, _) = reference_run
    run_campaign(load_campaign(cfg_path).with_overrides(samples=N + 400), tmp_path / "g.nc",
                 progress=False)
    data, _ = _data(tmp_path / "g.nc")
    for k in ref:
        np.testing.assert_array_equal(ref[k], data[k][:N], err_msg=k)


def test_chunks_computed_together_are_the_chunks_computed_alone(reference_run):
    """The serial runner computes consecutive chunks in one call and saves them one by one
    (runner._next_batch): that holds only if a chunk's numbers do not depend on the call."""
    from penrisk.campaign.engine import compute_chunk

    cfg_path, _, (ref, _) = reference_run
    cfg = load_campaign(cfg_path)
    together = compute_chunk(cfg, 0, 3 * CHUNK)
    for i0 in range(0, 3 * CHUNK, CHUNK):
        alone = compute_chunk(cfg, i0, i0 + CHUNK)
        for k, a in alone.items():
            np.testing.assert_array_equal(together[k][i0:i0 + CHUNK], a, err_msg=k)
    for k, a in ref.items():  # and the runner's result (flags stored as int8)
        np.testing.assert_array_equal(np.asarray(together[k]).astype(a.dtype), a[:3 * CHUNK],
                                      err_msg=k)


def test_a_run_assembles_from_kept_and_read_back_chunks_alike(reference_run, tmp_path,
                                                                monkeypatch):
    """A run whose size may grow (--until-halfwidth) assembles its result at the end, from
    the chunks it kept in memory, and from their files beyond runner.FRESH_MAX_BYTES: here
    about two chunks' worth are kept.  It is held against the reference run, whose result
    was written batch by batch while it ran: the two ways of writing agree."""
    import penrisk.campaign.runner as runner

    cfg_path, _, (ref, _) = reference_run
    monkeypatch.setattr(runner, "FRESH_MAX_BYTES", 2 * 200 * CHUNK)
    kept = []
    real_keep = runner._Fresh.keep

    def keep(self, path, arrays):
        kept.append(path)
        real_keep(self, path, arrays)

    monkeypatch.setattr(runner._Fresh, "keep", keep)
    # a half-width of 1 is met at the first size: the run is the reference's
    run_campaign(load_campaign(cfg_path), tmp_path / "k.nc", progress=False, until_halfwidth=1.0)
    assert len(kept) == N // CHUNK
    _assert_same(ref, _data(tmp_path / "k.nc")[0])


def test_the_result_is_written_on_the_helper_thread_while_the_kernel_runs(
        reference_run, tmp_path, monkeypatch):
    """On one machine the serial runner writes each batch's chunks, and its rows of the
    result file, on its helper thread while the kernel runs the next batch
    (runner._run_serial): here each batch's write waits until the next batch's kernel has
    started (a runner that waited for the write before the next kernel would wait out the
    30 s and fail); the result is the reference's, every row written once, and nothing
    is left beside it."""
    import threading

    import penrisk.campaign.runner as runner

    cfg_path, _, (ref, _) = reference_run
    cfg = load_campaign(cfg_path)
    writes, waited, started = [], [], []
    cond = threading.Condition()
    real_write, real_run = runner._ResultFile.write, runner.run_sample

    def write(self, i0, i1, arrays):
        writes.append((i0, i1, threading.current_thread().name))
        if i1 < cfg.samples:
            with cond:
                waited.append(cond.wait_for(lambda: i1 in started, timeout=30.0))
        real_write(self, i0, i1, arrays)

    def run_sample(cfg_, sample):
        with cond:
            started.append(int(sample.sampled["sample"][0]))
            cond.notify_all()
        return real_run(cfg_, sample)

    monkeypatch.setattr(runner._ResultFile, "write", write)
    monkeypatch.setattr(runner, "run_sample", run_sample)
    out = tmp_path / "streamed.nc"
    run_campaign(cfg, out, progress=False)
    assert waited and all(waited)
    assert len(writes) >= 2 and all(t.startswith("penrisk-helper") for *_, t in writes)
    rows = sorted((i0, i1) for i0, i1, _ in writes)
    assert rows[0][0] == 0 and rows[-1][1] == N
    assert all(a[1] == b[0] for a, b in zip(rows, rows[1:]))  # each row once
    _assert_same(ref, _data(out)[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["streamed.nc"]


def test_the_next_batch_is_sampled_while_the_kernel_runs(reference_run, tmp_path,
                                                          monkeypatch):
    """runner._run_serial starts sampling batch k+1 before the kernel runs batch k: here each
    batch's kernel waits until the next batch's sampling has begun (a runner that sampled
    after the kernel would wait out the 30 s and fail), and the result is the reference's."""
    import threading

    import penrisk.campaign.runner as runner

    cfg_path, _, (ref, _) = reference_run
    cfg = load_campaign(cfg_path)
    real_sample, real_run = runner.sample_rows, runner.run_sample
    started, waited = [], []
    cond = threading.Condition()

    def sample_rows(cfg_, i0, i1, plan):
        with cond:
            started.append(i0)
            cond.notify_all()
        return real_sample(cfg_, i0, i1, plan)

    def run_sample(cfg_, sample):
        end = int(sample.sampled["sample"][-1]) + 1
        if end < cfg.samples:
            with cond:
                waited.append(cond.wait_for(lambda: end in started, timeout=30.0))
        return real_run(cfg_, sample)

    monkeypatch.setattr(runner, "sample_rows", sample_rows)
    monkeypatch.setattr(runner, "run_sample", run_sample)
    run_campaign(cfg, tmp_path / "ahead.nc", progress=False)
    assert len(waited) >= 2 and all(waited), waited
    _assert_same(ref, _data(tmp_path / "ahead.nc")[0])


def test_a_fault_in_the_sampling_ahead_stops_the_run_and_keeps_the_chunks_before(
        reference_run, tmp_path, monkeypatch):
    """The serial runner samples the next batch on a second thread while the kernel runs
    (runner._run_serial): a fault there is the run's error, raised in the caller's thread,
    every batch before it is kept for --resume, and nothing is left running."""
    import threading

    import penrisk.campaign.runner as runner

    cfg_path, _, (ref, _) = reference_run
    cfg = load_campaign(cfg_path)
    assert cfg.solver.adaptive  # sampled ahead: the shipped campaign runs under step control
    real, threads, faulty = runner.sample_rows, [], []

    def sample_rows(cfg_, i0, i1, plan):
        threads.append(threading.current_thread().name)
        if i0 <= 3 * CHUNK < i1:  # the batch that holds the fourth chunk
            faulty.append(i0)
            raise MemoryError(f"samples {i0}..{i1 - 1}")
        return real(cfg_, i0, i1, plan)

    monkeypatch.setattr(runner, "sample_rows", sample_rows)
    out = tmp_path / "faulty.nc"
    with pytest.raises(MemoryError, match="samples "):
        run_campaign(cfg, out, progress=False)
    assert threads[0] == threading.current_thread().name  # the first batch, before any kernel
    assert len(threads) >= 3 and all(t.startswith("penrisk-helper") for t in threads[1:])
    assert not any(t.name.startswith("penrisk-helper") for t in threading.enumerate())
    assert not out.exists()
    assert not list(tmp_path.glob(".*.tmp"))  # the result file being written is gone
    kept = len(list(partial_dir(out).glob("chunk_*.npz")))
    assert kept == faulty[0] // CHUNK >= 2  # every chunk of the batches before the fault
    monkeypatch.setattr(runner, "sample_rows", real)
    run_campaign(cfg, out, resume=True, progress=False)
    _assert_same(ref, _data(out)[0])


def test_resume_after_kill_equals_uninterrupted_run(reference_run, tmp_path):
    # Twelve times the reference run: after its first chunks the runner computes about a
    # second of chunks per call, and the kill must land before the last call ends.
    cfg_path = _config(tmp_path, samples=12 * N, name="long")
    out = tmp_path / "killed.nc"
    proc = subprocess.Popen([sys.executable, "-m", "penrisk", "run", str(cfg_path), "-o", str(out),
                             "--quiet"])
    part = partial_dir(out)
    deadline = time.time() + 120
    while (time.time() < deadline and proc.poll() is None
           and len(list(part.glob("chunk_*.npz"))) < 2):
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before the kill"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    landed = len(list(part.glob("chunk_*.npz")))
    assert 2 <= landed < 12 * N // CHUNK, "the kill should land mid-run"
    assert not out.exists()
    cfg = load_campaign(cfg_path)
    with pytest.raises(ResumeError, match="pass --resume to continue it"):
        run_campaign(cfg, out, progress=False)
    from penrisk.cli import main
    assert main(["run", str(cfg_path), "-o", str(out), "--resume", "--quiet"]) == 0
    data, _ = _data(out)
    run_campaign(cfg, tmp_path / "whole.nc", progress=False)
    _assert_same(_data(tmp_path / "whole.nc")[0], data)
    for k in reference_run[2][0]:
        np.testing.assert_array_equal(reference_run[2][0][k], data[k][:N], err_msg=k)
    assert not part.exists()


def test_resume_refuses_a_changed_run_naming_what_changed(reference_run, tmp_path):
    cfg_path, _, _ = reference_run
    out = tmp_path / "r.nc"
    part = partial_dir(out)
    part.mkdir()
    cfg = load_campaign(cfg_path)
    from penrisk.campaign.runner import _write_manifest
    _write_manifest(part, cfg)
    with pytest.raises(ResumeError, match=r"seed \(20261212 -> 7\) changed"):
        run_campaign(cfg.with_overrides(seed=7), out, resume=True, progress=False)
    with pytest.raises(ResumeError, match=rf"samples \({N} -> {N + 1}\) changed"):
        run_campaign(cfg.with_overrides(samples=N + 1), out, resume=True, progress=False)
    other = _config(tmp_path, extra="\n# edited\n", name="edited")
    with pytest.raises(ResumeError, match="the config file's content changed"):
        run_campaign(load_campaign(other), out, resume=True, progress=False)


def test_resume_of_a_finished_result_does_nothing(reference_run, capsys):
    cfg_path, out, _ = reference_run
    mtime = out.stat().st_mtime_ns
    run_campaign(load_campaign(cfg_path), out, resume=True, progress=False)
    assert "already finished" in capsys.readouterr().err
    assert out.stat().st_mtime_ns == mtime
    with pytest.raises(ResumeError, match="exists; pass --overwrite"):
        run_campaign(load_campaign(cfg_path), out, progress=False)


def test_resume_with_nothing_to_resume_starts_afresh(reference_run, tmp_path):
    cfg_path, _, (ref, _) = reference_run
    out = tmp_path / "fresh.nc"
    run_campaign(load_campaign(cfg_path), out, resume=True, progress=False)
    _assert_same(ref, _data(out)[0])


def test_dask_local_cluster_equals_one_machine(reference_run, tmp_path):
    pytest.importorskip("distributed")
    cfg_path, _, (ref, _) = reference_run
    out = tmp_path / "dask.nc"
    run_campaign(load_campaign(cfg_path), out, dask="local:2", progress=False)
    _assert_same(ref, _data(out)[0])


@pytest.mark.parametrize("sampler", ["sobol", "lhs"])
def test_quasi_random_samplers_run_and_are_reproducible(tmp_path, sampler):
    cfg = load_campaign(_config(tmp_path, samples=800, chunk=300, sampler=sampler))
    run_campaign(cfg, tmp_path / "a.nc", progress=False)
    import dataclasses
    run_campaign(dataclasses.replace(cfg, chunk_size=800), tmp_path / "b.nc", progress=False)
    a, attrs = _data(tmp_path / "a.nc")
    _assert_same(a, _data(tmp_path / "b.nc")[0])
    assert attrs["sampler"] == sampler
    if sampler == "sobol":
        assert set(np.unique(a["replicate"])) == set(range(16))


# ---------------------------------------------------------------- bad configs

BAD = {
    "unknown key": ("[success]\ndepth_min_m", "[success]\ndepht_min_m",
                    r"unknown key success.depht_min_m \(did you mean 'depth_min_m'\?\)"),
    "missing key": ("seed = 20261212\n", "", r"missing key campaign.seed"),
    "inverted window": ("depth_max_m = 0.80", "depth_max_m = 0.10",
                        r"success depth window \[0.3, 0.1\] m is empty or inverted"),
    "impossible distribution": ('low = 40.0, high = 60.0', 'low = 60.0, high = 40.0',
                                r"impact.v0_mps: low = 60 must be below high = 40"),
    "unknown distribution": ('dist = "uniform", low = 40.0', 'dist = "uniformm", low = 40.0',
                             r"unknown distribution 'uniformm' \(did you mean 'uniform'\?\)"),
    "unphysical range": ('Cd = {dist = "truncnormal", mean = 0.8, sd = 0.2, low = 0.3, high = 1.6}',
                         'Cd = {dist = "normal", mean = 0.8, sd = 0.2}',
                         r"soils.drift.Cd = normal\(.*\) can give values outside the physical range"),
    "unknown soil": ("soils = {drift = 0.4, crusty = 0.6}", "soils = {drift = 0.4, crusti = 0.6}",
                     r"terrains.rock_free_plains.soils names unknown soil class 'crusti' "
                     r"\(did you mean 'crusty'\?\)"),
    "bad sampler": ('sampler = "random"', 'sampler = "sobel"',
                    r"campaign.sampler = 'sobel' \(did you mean 'sobol'\?\)"),
    "rock abundance": ("rock_abundance = 0.30", "rock_abundance = 1.5",
                       r"terrains.rock_strewn.rock_abundance = 1.5 must be in \[0, 1\)"),
    "soil mix not summing to 1": ("soils = {drift = 0.4, crusty = 0.6}",
                                  "soils = {drift = 0.4, crusty = 0.5}",
                                  r"terrains.rock_free_plains.soils weights sum to 0.9: .* "
                                  r"must sum to 1"),
    "boolean as text": ("no_bottoming = true", 'no_bottoming = "false"',
                        r"success.no_bottoming = 'false' must be true or false"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_config_is_refused_before_compute_naming_key_and_file(tmp_path, case):
    old, new, message = BAD[case]
    text = REFERENCE.read_text()
    assert old in text, old
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(CampaignConfigError, match=message) as exc:
        load_campaign(path)
    assert str(path) in str(exc.value)


def test_design_grid_over_several_keys_covers_every_combination(tmp_path):
    extra = ('\n[design]\n"limiter.f_lim_N" = [15000.0, 24500.0, 30000.0]\n'
             '"limiter.stroke_m" = [0.05, 0.0864]\n')
    cfg = load_campaign(_config(tmp_path, samples=36 * 4, chunk=50, extra=extra))
    assert len(cfg.designs) == 6
    run_campaign(cfg, tmp_path / "d.nc", progress=False)
    data, _ = _data(tmp_path / "d.nc")
    pairs = set(zip(data["design"], data["limiter.f_lim_N"], data["limiter.stroke_m"]))
    assert pairs == {(k, d["limiter.f_lim_N"], d["limiter.stroke_m"]) for k, d in enumerate(cfg.designs)}
    assert np.all(np.bincount(data["design"]) == 24)


def test_dask_workers_run_one_numba_thread_and_leave_this_process_alone(tmp_path):
    pytest.importorskip("distributed")
    import numba

    from penrisk.campaign.runner import _connect
    before = os.environ.get("NUMBA_NUM_THREADS")
    client, cluster = _connect("local:1")
    try:
        assert client.run(lambda: __import__("numba").config.NUMBA_NUM_THREADS) == {
            w: 1 for w in client.scheduler_info()["workers"]}
    finally:
        client.close()
        cluster.close()
    assert os.environ.get("NUMBA_NUM_THREADS") == before
    assert numba.config.NUMBA_NUM_THREADS >= 1


def test_the_shipped_tolerances_hold_against_a_fine_fixed_step(tmp_path, reference_run):
    """The reference config's [solver] tolerances (depth 1e-4 m, peaks 1 %) choose each
    sample's steps; against the same samples on a fixed 1e-6 s step they hold, and the
    result keeps the steps each sample took and the tolerances."""
    cfg_path, _, (ref, attrs) = reference_run
    assert attrs["solver_depth_tol_m"] == 1e-4 and attrs["solver_peak_rel_tol"] == 0.01
    assert (ref["dt_min_s"] < ref["dt_max_s"]).all() and not ref["tolerance_missed"].any()
    text = cfg_path.read_text()
    assert "depth_tol_m = 1e-4\npeak_rel_tol = 0.01\n" in text
    path = tmp_path / "fine.toml"
    path.write_text(text.replace("depth_tol_m = 1e-4\npeak_rel_tol = 0.01\n", "dt_s = 1e-6\n"))
    n = 300
    cfg = load_campaign(path).with_overrides(samples=n)
    run_campaign(cfg, tmp_path / "fine.nc", progress=False)
    fine, fine_attrs = _data(tmp_path / "fine.nc")
    assert fine_attrs["solver_dt_s"] == 1e-6 and (fine["dt_min_s"] == 1e-6).all()
    ok = ~(fine["timed_out"] | fine["diverged"]).astype(bool)
    assert ok.sum() > 250 and fine["bottomed"].any() and fine["rock_hit"].any()
    np.testing.assert_allclose(ref["depth_m"][:n][ok], fine["depth_m"][ok], rtol=0, atol=1e-4)
    for peak in ("payload_peak_g", "nose_peak_g"):
        np.testing.assert_allclose(ref[peak][:n][ok], fine[peak][ok], rtol=0.01)
    assert ref["n_steps"][:n].mean() < fine["n_steps"].mean() / 50


def test_run_command_prints_the_answer_and_refuses_bad_arguments(tmp_path, capsys):
    from penrisk.cli import main
    cfg = _config(tmp_path, samples=200, chunk=100)
    out = tmp_path / "cli.nc"
    assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert f"result written to {out}" in text and "P(success)" in text and "rock_strewn" in text
    assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert main(["run", str(cfg), "-o", str(tmp_path / "x.nc"), "--samples", "0"]) == 2
    assert "--samples 0: must be >= 1" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml does not exist" in capsys.readouterr().err


def test_until_halfwidth_grows_the_samples_until_the_interval_is_narrow(tmp_path, capsys):
    cfg = load_campaign(_config(tmp_path, samples=400, chunk=200))
    out = tmp_path / "until.nc"
    run_campaign(cfg, out, until_halfwidth=0.06, progress=True)
    data, attrs = _data(out)
    n = attrs["samples"]
    assert n > 400 and n % 200 == 0
    from penrisk.campaign.stats import success_interval
    widths = []
    for t in range(4):
        m = data["terrain"] == t
        _, lo, hi = success_interval(data["success"][m], data["replicate"][m], "random")
        widths.append((hi - lo) / 2)
    assert max(widths) <= 0.06
    assert "growing to" in capsys.readouterr().err
    # The grown run's first rows are the small run's: nothing computed was thrown away.
    run_campaign(cfg, tmp_path / "small.nc", progress=False)
    small, _ = _data(tmp_path / "small.nc")
    np.testing.assert_array_equal(small["depth_m"], data["depth_m"][:400])
    with pytest.raises(ResumeError, match="needs the random or sobol sampler"):
        run_campaign(load_campaign(_config(tmp_path, samples=100, sampler="lhs", name="l")),
                     tmp_path / "lhs.nc", until_halfwidth=0.05, progress=False)
    assert not partial_dir(tmp_path / "lhs.nc").exists()  # refused before anything was written


def test_bad_dask_address_is_refused_before_anything_is_written(tmp_path):
    cfg = load_campaign(_config(tmp_path, samples=100, chunk=100))
    with pytest.raises(ResumeError, match=r"--dask 'local:two': use local:N"):
        run_campaign(cfg, tmp_path / "d.nc", dask="local:two", progress=False)
    with pytest.raises(ResumeError, match="use local:N or a scheduler address"):
        run_campaign(cfg, tmp_path / "d.nc", dask="myhost:8786", progress=False)
    for n in ("0", "-1"):  # these waited forever for a worker
        with pytest.raises(ResumeError, match="needs at least one worker"):
            run_campaign(cfg, tmp_path / "d.nc", dask=f"local:{n}", progress=False)
    assert not partial_dir(tmp_path / "d.nc").exists()
