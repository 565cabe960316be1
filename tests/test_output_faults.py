"""No silent failures on the output side: a run's lock, outputs that cannot be written
(read-only or missing directories, a directory in the way, a full disk), damaged result
files, ``--json -`` on stdout, orphan temporaries of a killed run, an unreachable dask
scheduler, and a calibration whose every prediction diverged or timed out.

Every fault is a named :class:`penrisk.errors.InputError` (exit status 2 from the CLI)
that names the path, found before the work starts wherever it can be."""

import errno
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import penrisk
from penrisk.campaign import load_campaign, run_campaign
from penrisk.campaign.runner import partial_dir
from penrisk.cli import main
from penrisk.errors import InputError, OutputError

from conftest import config_with

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "campaigns" / "mml_mars_reference.toml"


def _config(tmp_path, samples=200, chunk=100, name="small"):
    text = config_with(REFERENCE.read_text(), samples=samples, chunk_size=chunk)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _data(path):
    import xarray as xr
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return {k: ds[k].values.copy() for k in ds.data_vars}


def _temporaries(root):
    return sorted(str(p) for p in Path(root).rglob("*.tmp"))


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A small finished campaign result (200 samples in two chunks) and its config."""
    tmp = tmp_path_factory.mktemp("faults")
    cfg = _config(tmp)
    out = tmp / "small.nc"
    run_campaign(load_campaign(cfg), out, progress=False)
    return cfg, out


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """A directory without write permission.  Root may write anywhere whatever the mode
    bits say, so there ``os.access`` is asked what it would tell an ordinary user."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    if os.geteuid() == 0:
        real, target = os.access, os.path.realpath(d)

        def access(path, mode, *args, **kwargs):
            if os.path.realpath(path) == target and mode & os.W_OK:
                return False
            return real(path, mode, *args, **kwargs)
        monkeypatch.setattr(os, "access", access)
    yield d
    d.chmod(0o755)


@pytest.fixture
def no_compute(monkeypatch):
    """Fail the test if a campaign chunk or an impact is computed."""
    def forbidden(*args, **kwargs):
        raise AssertionError("computed before the output was checked")
    import importlib
    for module, name in (("penrisk.campaign.runner", "compute_chunk"),
                         ("penrisk.simulate", "simulate")):
        monkeypatch.setattr(importlib.import_module(module), name, forbidden)


# --------------------------------------------------------------------------- 1. the lock

def test_a_live_run_holds_a_lock_that_a_second_run_and_resume_respect(tmp_path, capsys):
    cfg = _config(tmp_path, samples=40000, chunk=200, name="long")
    out = tmp_path / "long.nc"
    proc = subprocess.Popen([sys.executable, "-m", "penrisk", "run", str(cfg), "-o", str(out),
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    part = partial_dir(out)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not list(part.glob("chunk_*.npz")):
            assert proc.poll() is None, "the run ended early"
            time.sleep(0.05)
        assert list(part.glob("chunk_*.npz")), "no chunk landed in time"
        for extra in ([], ["--resume"], ["--overwrite"]):
            assert main(["run", str(cfg), "-o", str(out), "--quiet", *extra]) == 2
            err = capsys.readouterr().err
            assert "is being written by another penrisk run" in err, err
            assert f"pid {proc.pid}" in err and str(out) in err, err
        assert proc.poll() is None, "the live run must not be disturbed"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # The OS released the lock with the process: no stale lock, the next run sees an
    # interrupted run.
    assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 2
    assert "pass --resume to continue it" in capsys.readouterr().err


def test_a_second_lock_holder_is_named(tmp_path, capsys, no_compute):
    import fcntl
    cfg = _config(tmp_path)
    out = tmp_path / "small.nc"
    lock = tmp_path / ".small.nc.lock"
    with open(lock, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        f.write("4242\n")
        f.flush()
        assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "pid 4242" in err and str(out) in err and str(lock) in err
        from penrisk.campaign.runner import RunLockedError
        with pytest.raises(RunLockedError):
            run_campaign(load_campaign(cfg), out, progress=False)
    assert not out.exists() and not partial_dir(out).exists()


# ----------------------------------------------------------- 2. outputs that cannot be written

def test_check_writable_names_the_fault_and_creates_nothing(tmp_path, read_only):
    from penrisk.io.files import check_writable
    assert issubclass(OutputError, InputError)
    with pytest.raises(OutputError, match="read-only"):
        check_writable(read_only / "x.json", "--json")
    with pytest.raises(OutputError, match=r"directory .*missing.* does not exist"):
        check_writable(tmp_path / "missing" / "x.json", "--json")
    with pytest.raises(OutputError, match="is a directory"):
        check_writable(tmp_path, "--json", overwrite=True)
    (tmp_path / "there.json").write_text("{}")
    with pytest.raises(OutputError, match="exists; pass --overwrite"):
        check_writable(tmp_path / "there.json", "-o")
    check_writable(tmp_path / "there.json", "-o", overwrite=True)
    check_writable(tmp_path / "new.json", "--json")
    check_writable("-", "--json", stdout_ok=True)
    with pytest.raises(OutputError, match="is a file, not a directory"):
        check_writable(tmp_path / "there.json", "-o", directory=True)
    check_writable(tmp_path / "newdir", "-o", directory=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro", "there.json"]


def test_run_refuses_unwritable_outputs_before_any_work(tmp_path, capsys, read_only, no_compute):
    cfg = _config(tmp_path)
    cases = [
        (["-o", str(read_only / "x.nc")], "read-only"),
        (["-o", str(tmp_path / "missing" / "x.nc")], "does not exist"),
        (["-o", str(read_only), "--overwrite"], "is a directory"),
        (["-o", str(tmp_path), "--overwrite"], "is a directory"),
    ]
    for extra, what in cases:
        assert main(["run", str(cfg), "--quiet", *extra]) == 2, extra
        err = capsys.readouterr().err
        assert what in err and extra[1] in err, (extra, err)
    with pytest.raises(OutputError, match="read-only"):
        run_campaign(load_campaign(cfg), read_only / "x.nc", progress=False)
    assert list(read_only.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro", "small.toml"]


def test_other_commands_refuse_unwritable_outputs_before_any_work(result, tmp_path, capsys,
                                                                  read_only, no_compute):
    _, res = result
    cases = [
        ["simulate", "--v0", "9.6", "--json", str(read_only / "x.json")],
        ["simulate", "--v0", "9.6", "--trace", str(read_only / "x.nc")],
        ["simulate", "--v0", "9.6", "--json", str(tmp_path)],
        ["query", str(res), "--json", str(read_only / "q.json")],
        ["report", str(res), "-o", str(read_only / "report")],
        ["report", str(res), "-o", str(read_only)],
        ["presets", "--json", str(read_only / "p.json")],
    ]
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert argv[-1] in err and ("read-only" in err or "is a directory" in err), (argv, err)
    assert list(read_only.iterdir()) == []


def test_a_full_disk_is_named_and_leaves_no_temporaries(tmp_path, capsys, monkeypatch):
    real_write_text = pathlib.Path.write_text

    def full(self, text, *args, **kwargs):
        real_write_text(self, text[:10], *args, **kwargs)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(pathlib.Path, "write_text", full)
    out = tmp_path / "x.json"
    assert main(["simulate", "--v0", "9.6", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "no space left on device" in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_during_a_run_keeps_the_chunks_for_resume(result, tmp_path, capsys,
                                                              monkeypatch):
    cfg, ref = result
    out = tmp_path / "full.nc"
    real_savez = np.savez
    calls = []

    def savez(f, **arrays):
        calls.append(1)
        if len(calls) == 2:  # the second chunk finds the disk full
            f.write(b"PK\x03\x04 half a chunk")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_savez(f, **arrays)
    monkeypatch.setattr(np, "savez", savez)
    assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "no space left on device" in err and str(partial_dir(out)) in err and "--resume" in err
    assert _temporaries(tmp_path) == [] and not out.exists()
    assert len(list(partial_dir(out).glob("chunk_*.npz"))) == 1
    monkeypatch.undo()

    # the disk fills up while the result is written (on the runner's helper thread)
    import h5netcdf
    real_create = h5netcdf.File.create_variable

    def create_variable(self, name, *args, **kwargs):
        if name == "depth_m":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_create(self, name, *args, **kwargs)
    monkeypatch.setattr(h5netcdf.File, "create_variable", create_variable)
    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"cannot write {out}" in err and "no space left on device" in err, err
    assert _temporaries(tmp_path) == [] and not out.exists()
    assert len(list(partial_dir(out).glob("chunk_*.npz"))) == 2
    monkeypatch.undo()

    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--resume"]) == 0
    a, b = _data(ref), _data(out)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


# --------------------------------------------------------------------- damaged result files

def _damage(src, dst, variable=None):
    """Copy ``src`` to ``dst`` with bytes overwritten in ``variable``'s first chunk, or at
    the start of the file."""
    import h5py
    shutil.copy(src, dst)
    offset = 0
    if variable is not None:
        with h5py.File(src, "r") as f:
            info = f[variable].id.get_chunk_info(0)
            offset = info.byte_offset + info.size // 2
    with open(dst, "r+b") as f:
        f.seek(offset)
        f.write(np.random.default_rng(1).bytes(64))
    return dst


@pytest.mark.parametrize("variable", ["impact.v0_mps", "depth_m", None])
def test_a_damaged_result_is_a_named_error(result, tmp_path, capsys, variable):
    cfg, ref = result
    bad = _damage(ref, tmp_path / "bad.nc", variable)
    for argv in (["query", str(bad)], ["report", str(bad), "-o", str(tmp_path / "rep")],
                 ["query", str(ref), "--versus", str(bad)],
                 ["run", str(cfg), "-o", str(bad), "--resume", "--quiet"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert str(bad) in err and "Traceback" not in err, (argv, err)
        if variable is not None:
            assert "is damaged" in err and variable in err, (argv, err)
        if argv[0] == "run":
            assert "--overwrite" in err
    assert not (tmp_path / "rep").exists()


def test_a_damaged_chunk_is_recomputed_on_resume(result, tmp_path, capsys, monkeypatch):
    cfg, ref = result
    out = tmp_path / "chunky.nc"
    import penrisk.campaign.runner as runner

    def killed(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(runner, "_assemble", killed)
    assert main(["run", str(cfg), "-o", str(out), "--quiet"]) == 130
    monkeypatch.undo()
    chunk = sorted(partial_dir(out).glob("chunk_*.npz"))[0]
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2: len(data) // 2 + 32] = b"\xff" * 32
    chunk.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--resume"]) == 0
    assert f"{chunk.name} is damaged" in capsys.readouterr().err
    a, b = _data(ref), _data(out)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


# ---------------------------------------------------------------------- 3. --json - on stdout

def test_json_dash_writes_json_to_stdout(result, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _, res = result
    assert main(["presets", "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert set(json.loads(cap.out)) == {"probes", "soils"} and "PROBES" in cap.err
    assert main(["simulate", "--v0", "9.6", "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["depth_m"] > 0 and "depth" in cap.err
    assert main(["query", str(res), "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert len(json.loads(cap.out)["cells"]) == 6 and "P(success)" in cap.err
    assert main(["compare", "paper-table5", "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert len(json.loads(cap.out)["tests"]) > 0 and "RMSE" in cap.err
    assert list(tmp_path.iterdir()) == []  # no file named "-"


# ------------------------------------------------------------------- 4. orphan temporaries

def test_a_run_removes_orphan_temporaries_of_its_output(result, tmp_path, capsys):
    cfg, _ = result
    out = tmp_path / "small.nc"
    orphan = tmp_path / ".small.nc.99999999.tmp"   # a run SIGKILLed while it assembled
    orphan.write_bytes(b"\x89HDF half a result")
    part = partial_dir(out)
    part.mkdir()
    from penrisk.campaign.runner import _write_manifest
    _write_manifest(part, load_campaign(cfg))
    inner = [part / ".chunk_000000_0_100.npz.99999999.tmp", part / ".manifest.json.tmp"]
    for p in inner:
        p.write_bytes(b"half")
    others = [tmp_path / ".other.nc.99999999.tmp", tmp_path / ".small.nc.notes.tmp"]
    for p in others:
        p.write_bytes(b"not ours")
    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--resume"]) == 0
    err = capsys.readouterr().err
    assert not orphan.exists() and str(orphan) in err
    assert all(p.exists() for p in others)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(  # and no lock file
        ["small.nc"] + [p.name for p in others])


# ------------------------------------------------------------------- 5. an unreachable dask

def test_an_unreachable_dask_scheduler_is_a_quick_named_error(result, tmp_path, capsys):
    pytest.importorskip("distributed")
    cfg, _ = result
    out = tmp_path / "d.nc"
    from penrisk.campaign.runner import ClusterError
    t0 = time.perf_counter()
    with pytest.raises(ClusterError, match=r"tcp://127\.0\.0\.1:1"):
        run_campaign(load_campaign(cfg), out, dask="tcp://127.0.0.1:1", dask_timeout=1.0,
                     progress=False)
    assert main(["run", str(cfg), "-o", str(out), "--quiet", "--dask", "tcp://127.0.0.1:1",
                 "--dask-timeout", "1"]) == 2
    err = capsys.readouterr().err
    assert "tcp://127.0.0.1:1" in err and "scheduler" in err, err
    assert time.perf_counter() - t0 < 20
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------- 6. a calibration of nothing

def test_calibrate_refuses_when_every_prediction_timed_out(tmp_path, capsys):
    from penrisk.calibration import calibrate
    from penrisk.calibration.fit import CalibrationError
    from penrisk.measurements import write_drop_tests
    # 300 000 t at 900 m/s: no soil stops it within the give-up time
    table = {"tests": [{"test_id": f"A{i}", "soil": "wf34", "v0_mps": 900.0 + 10 * i,
                        "m_prim_kg": 3e8, "m_payload_kg": 22.2, "f_lim_N": 6240.0,
                        "depth_m": 0.5} for i in range(3)],
             "soils": {"wf34": penrisk.presets.WF34}}
    camp = write_drop_tests(table, tmp_path / "hopeless")
    with pytest.raises(CalibrationError, match="every prediction diverged or timed out"):
        calibrate(camp, cv=None)
    out = tmp_path / "cal.json"
    assert main(["calibrate", str(camp), "--cv", "none", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert "every prediction diverged or timed out" in err and "--dt" in err, err
    assert not out.exists()
