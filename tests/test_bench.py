"""The benchmark's alternatives compute the same model as the kernel; run_bench returns every
figure issues 5 and 13 name.  No timing is asserted here."""

import os

import numpy as np
import pytest

import penrisk
from penrisk.core.layout import DT, N_INPUTS
from penrisk.core.stability import SAFETY, check_step, max_stable_dt
from penrisk.presets import LAB, MARS_DEM, MML, WF34
from penrisk.simulate import rows_from_table

LAB_V0 = np.array([3.0, 6.5, 9.6, 10.0])
MML_V0 = np.array([40.0, 50.0, 60.0])  # 60 m/s bottoms the limiter out


def _rows(probe, soil, v0s, dt=1e-5):
    base = penrisk.Impact(probe, soil, float(v0s[0]), solver=penrisk.Solver(dt_s=dt))
    return rows_from_table({"v0_mps": np.asarray(v0s, float)}, base)


def _mixed_rows():
    return np.vstack([_rows(LAB, WF34, LAB_V0), _rows(MML, MARS_DEM, MML_V0)])


def _kernel(rows):
    out, _ = penrisk.run_rows(rows)
    return out


# ---------------------------------------------------------------- NumPy RK23

def test_numpy_rk23_agrees_with_kernel():
    from penrisk.bench.numpy_rk23 import run_numpy

    rows = _mixed_rows()
    k = _kernel(rows)
    n = run_numpy(rows)
    np.testing.assert_allclose(n["depth_m"], k["depth_m"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(n["n_steps"], k["n_steps"])
    np.testing.assert_array_equal(n["bottomed"], k["bottomed"])
    np.testing.assert_allclose(n["payload_peak_g"], k["payload_peak_g"], rtol=1e-9)
    np.testing.assert_allclose(1e3 * n["crush_m"], k["crush_mm"], rtol=0, atol=1e-9)
    assert k["bottomed"].any() and not k["bottomed"].all()  # both limiter regimes covered


def test_numpy_rk23_rigid_payload_and_own_dt():
    import dataclasses as dc

    from penrisk.bench.numpy_rk23 import run_numpy

    rows = np.vstack([_rows(dc.replace(LAB, limiter=None), WF34, [3.1, 9.6], dt=2e-5),
                      _rows(LAB, WF34, [5.0])])
    k = _kernel(rows)
    n = run_numpy(rows)
    np.testing.assert_allclose(n["depth_m"], k["depth_m"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(n["n_steps"], k["n_steps"])


# ---------------------------------------------------------------- plain C loop

@pytest.fixture(scope="module")
def c_loop():
    from penrisk.bench import c_reference

    loop = c_reference.load()
    if not loop.available:
        pytest.skip(f"no C loop: {loop.reason}")
    return loop


def test_c_loop_agrees_with_kernel(c_loop):
    from penrisk.core.layout import O_DEPTH, O_NSTEPS, O_PAYLOAD_G

    rows = _mixed_rows()
    k = _kernel(rows)
    out = c_loop.run_rows(rows)
    np.testing.assert_allclose(out[:, O_DEPTH], k["depth_m"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(out[:, O_NSTEPS], k["n_steps"])
    # -march=native may contract a*b+c into one FMA: rounding-level differences only.
    np.testing.assert_allclose(out[:, O_PAYLOAD_G], k["payload_peak_g"], rtol=1e-9)


def test_c_loop_depth_hardening_variant_agrees(c_loop):
    from penrisk.bench import c_reference
    from penrisk.core.layout import O_DEPTH, O_NSTEPS

    loop = c_reference.load("depth_hardening")
    if not loop.available:
        pytest.skip(loop.reason)
    model = penrisk.Model(["depth_hardening"])
    base = _mixed_rows()
    rows = np.hstack([base, np.full((len(base), 1), 0.7)])  # h = 0.7 m
    k, _ = penrisk.run_rows(rows, model=model)
    out = loop.run_rows(rows)
    np.testing.assert_allclose(out[:, O_DEPTH], k["depth_m"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(out[:, O_NSTEPS], k["n_steps"])
    assert rows.shape[1] == N_INPUTS + 1


# ---------------------------------------------------------------- run_bench

REQUIRED = ["kernel_ns_per_step_1thread", "kernel_ns_per_step_all_threads",
            "kernel_us_per_impact_1thread", "scipy_us_per_impact", "numpy_us_per_impact",
            "steps_per_impact_mml", "campaign_1e6_s", "profile_ns_per_step_1thread",
            "planar_ns_per_step_1thread", "threads", "depth_error_m"]


def test_run_bench_returns_every_required_key(tmp_path):
    import json

    from penrisk.bench.run import run_bench
    from penrisk.cli.bench import format_report
    from penrisk.io.files import write_json

    r = run_bench(quick=True, _n_impacts=4)
    for key in REQUIRED:
        assert key in r, key
    for method in ("kernel", "numpy", "scipy", "c"):
        assert method in r["depth_error_m"]
    for key in REQUIRED[:-2]:
        assert r[key] > 0
    assert r["threads"] >= 1
    assert r["depth_error_m"]["numpy"] == pytest.approx(r["depth_error_m"]["kernel"], abs=1e-12)
    names = [t["name"] for t in r["targets"]]
    assert len(names) == 12 and all(t["met"] in (True, False, None) for t in r["targets"])
    # the planar step was timed against the vertical one on the same impacts, on lanes
    # (a lane set at least), and the scalar loop beside it
    from penrisk.planar import LANES_MIN
    assert r["planar"]["over_vertical"] > 0 and "planar" in " ".join(names)
    assert r["planar"]["n_impacts"] >= LANES_MIN and r["planar_scalar_ns_per_step_1thread"] > 0
    # the profile's impacts all crossed their boundary and ran through its force laws
    assert r["profile"]["n_impacts"] > 0 and r["profile"]["over_homogeneous"] > 0
    # the step control takes fewer steps than the fixed 1e-5 s, and the bench checked its
    # accuracy against dt = 1e-6 s
    sc = r["step_control"]
    for case in ("mml_default", "mml_campaign", "lab"):
        assert sc[case]["steps_per_impact"] < sc[case]["steps_per_impact_fixed"]
        assert sc[case]["max_depth_error_m"] <= sc[case]["depth_tol_m"]
    # each campaign size was run twice (the second run over the first's file)
    rounds = sc["campaign"]["rounds_s"]
    assert len(rounds) == 2 and all(len(ts) == 2 and min(ts) > 0 for ts in rounds.values())
    # the cores each size's faster run kept busy: its CPU over its wall time, at most the
    # machine's cores (plus a little: the clocks are read apart)
    busy = sc["campaign"]["cores_busy"]
    assert set(busy) == set(rounds) and all(0.2 < c < os.cpu_count() + 0.2 for c in busy.values())
    text = format_report(r)
    assert "PASS" in text or "SHORT" in text
    assert "each size the faster of" in text
    path = tmp_path / "bench.json"
    write_json(r, path)
    back = json.loads(path.read_text())
    assert set(REQUIRED) <= set(back)
    assert not list(tmp_path.glob(".*.tmp"))


def test_a_campaign_line_that_falls_is_not_a_pass():
    # The case that gave a false PASS: the first run carried the layered variants'
    # compiles (86.8 s), so the line through the two runs fell toward 10^6 samples.
    from penrisk.bench.run import extrapolate_to_1e6

    t, unreliable = extrapolate_to_1e6({10_000: 86.8, 100_000: 21.4})
    assert unreliable and np.isnan(t)
    # a rising line is taken to 10^6: 10 s + 900 000 more samples at 1e-4 s each
    t, unreliable = extrapolate_to_1e6({10_000: 1.0, 100_000: 10.0})
    assert not unreliable and t == pytest.approx(10.0 + 900_000 * 1e-4)
    # the tests' tiny sizes take a falling line as flat (start-up noise)
    assert extrapolate_to_1e6({2_000: 3.0, 10_000: 2.9}, noisy_sizes=True) == (2.9, False)
    assert extrapolate_to_1e6({1_000_000: 43.5}) == (43.5, False)


def test_each_campaign_size_is_the_faster_of_interleaved_runs():
    # The false PASS of fec0013: one slow run of 10^4 samples tilted the line to 10^6 down.
    # Timed twice, interleaved, the slow spell falls on one run and the faster one is kept.
    from penrisk.bench.run import extrapolate_to_1e6, timed_rounds

    calls = []
    cost = {10_000: 3.0, 100_000: 5.0}

    def run(n):
        calls.append(n)
        return cost[n] + (2.0 if len(calls) == 1 else 0.0)  # the first run: a busy machine

    rounds = timed_rounds(run, (10_000, 100_000), 2)
    assert calls == [10_000, 100_000, 10_000, 100_000]
    assert rounds == {10_000: [5.0, 3.0], 100_000: [5.0, 5.0]}
    best = {n: min(ts) for n, ts in rounds.items()}
    # 2 s per 90 000 samples from 5 s at 10^5; the slow run alone would have given 5 s flat
    t, unreliable = extrapolate_to_1e6(best)
    assert not unreliable and t == pytest.approx(5.0 + 900_000 * 2.0 / 90_000)
