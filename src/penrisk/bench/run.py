"""Every measurement of ``penrisk bench`` (issue 5), in one run, on one machine and one model.

:func:`run_bench` returns a plain dict (what ``--json`` writes): the figures, the accuracy each
method reached, the machine, and a list of targets each marked met or short.  Nothing here
asserts a timing; the tests only check that every key is there.

The workload (issue 5): the shipped lab preset (test penetrator in WF 34 sand) at
``v0`` spread over 3-10 m/s and the Micro Mars Lander preset on the DEM Mars soil at
40-60 m/s, half and half, interleaved (a Monte Carlo batch comes in random order; a batch
sorted by cost would hand one thread all the slow impacts, see ``parallel_sorted_*``), all
at ``dt = 1e-5 s``.  The kernel is ``penrisk.BASELINE.kernel``, the module every model
variant goes through.

How each figure is measured
---------------------------
- Times: :func:`time.perf_counter`, each measurement repeated and the best taken (at least
  3), after a warm-up call (the kernel loads from numba's disk cache or compiles then).
- Kernel, one thread: ``numba.set_num_threads(1)`` then ``run_batch``; all threads:
  ``numba.config.NUMBA_NUM_THREADS``.  Per step = total time / total ``n_steps`` output.
  ``run_batch`` advances ``LANES`` impacts together per thread (``run_lanes_fixed``, SIMD across
  impacts), where the C loop takes one impact after another: the same model and step, each
  organised as its language makes natural.
- Plain C: ``c_loop.c``, the same model and step loop, one impact after another
  (:mod:`penrisk.bench.c_reference`), ``cc -O3 -march=native``.  Skipped, and said so, where
  there is no compiler.
- NumPy: :func:`penrisk.bench.numpy_rk23.run_numpy` on a batch large enough that NumPy's
  per-call overhead is spread thin: 4000 impacts (at 4000 and 16000 its cost per
  impact-step is the same within 2 %; at 1000 it is 1.7 times higher), in quick mode too.
- solve_ivp: ``method="RK23"`` on the reference implementation's right-hand side
  (:mod:`penrisk.reference.scipy_model`: the same docs/model/baseline.md baseline), one impact at a time,
  with only the stop and turning-point events (its peak sampling is left out: not part of
  the solve).  ``rtol`` is searched from loose to tight (``atol = rtol * 1e-3``) per preset,
  and the first whose depth error is no larger than the kernel's at 1e-5 s is kept.
- Accuracy: the depth error of every method against the kernel at ``dt = 1e-6 s`` (the
  fine-step reference) on an accuracy subset of each preset's ``v0`` range.
- Memory: ``tracemalloc`` (NumPy's allocations are traced) and ``ru_maxrss``, each in a fresh
  subprocess for the large batch so that nothing else in this run inflates the peak.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np

DT_S = 1e-5
DT_FINE_S = 1e-6
T_MAX_S = 2.0
LAB_V0 = (3.0, 10.0)
MML_V0 = (40.0, 60.0)
RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
ATOL_PER_RTOL = 1e-3

TARGETS = {
    "c_ratio": 1.3,          # kernel ns/step on one thread <= 1.3 x plain C
    "scipy_speedup": 100.0,  # per impact, at equal depth accuracy
    "numpy_speedup": 10.0,   # per impact
    "parallel_efficiency": 0.85,
    "cli_start_s": 2.0,
    "campaign_1e6_s": 15.0,  # the shipped Mars campaign at 10^6 samples, end to end
    "lab_speedup": 3.0,      # the lab workload at 1e-5 m and 1 % against fixed 1e-5 s
    "profile_ratio": 1.15,   # a one-layer soil profile's RK23 step over a homogeneous one
    "planar_ratio": 3.0,     # a planar (off-vertical) RK23 step over a vertical one
}

SIZES = {
    # n_kernel: kernel and C workload; n_numpy: NumPy batch; n_acc: accuracy subset per
    # preset (also the solve_ivp impacts); n_memory: the large-batch memory run.
    False: dict(n_kernel=4000, n_numpy=4000, n_acc=6, reps=5, n_memory=1_000_000),
    # 4000 in quick mode too: the lanes need some ten impacts each per thread before the
    # impacts that end a block beside idle lanes stop showing (400 gave 70 % efficiency).
    True: dict(n_kernel=4000, n_numpy=4000, n_acc=3, reps=3, n_memory=100_000),
}


# ---------------------------------------------------------------- helpers

def _best(fn, reps):
    """Best wall time of ``reps`` calls of ``fn`` [s], and the last result."""
    best = math.inf
    res = None
    for _ in range(max(3, reps)):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return best, res


def _wait_quiet(max_wait_s: float, threshold: float = 0.1) -> tuple[float, bool]:
    """Wait until other processes use less than ``threshold`` of the CPUs (at most
    ``max_wait_s``); returns ``(seconds waited, quiet)``."""
    t0 = time.perf_counter()
    while True:
        busy = cpu_busy(0.5)
        if busy is None or busy < threshold:
            return time.perf_counter() - t0, True
        if time.perf_counter() - t0 > max_wait_s:
            return time.perf_counter() - t0, False


def _best_rounds(fns: dict, rounds: int) -> dict:
    """``{name: (best time [s], last result)}`` of ``fns = {name: (threads, callable)}``,
    each called once per round, round after round (at least 3)."""
    import numba
    best = {k: (math.inf, None) for k in fns}
    for _ in range(max(3, rounds)):
        for k, (n, fn) in fns.items():
            numba.set_num_threads(n)
            t0 = time.perf_counter()
            out = fn()
            t = time.perf_counter() - t0
            if t < best[k][0]:
                best[k] = (t, out)
    return best


def _src_root() -> str:
    import penrisk
    return str(Path(penrisk.__file__).resolve().parent.parent)


def _env():
    env = dict(os.environ)
    root = _src_root()
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def machine_info() -> dict:
    import numba
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gib = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem_gib = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    from penrisk.bench.c_reference import find_compiler
    cc = find_compiler()
    cc_version = None
    if cc:
        try:
            cc_version = subprocess.run([cc, "--version"], capture_output=True, text=True,
                                        timeout=10).stdout.splitlines()[0]
        except (OSError, subprocess.SubprocessError, IndexError):
            cc_version = cc
    return {
        "cpu": cpu, "logical_cpus": os.cpu_count(), "memory_gib": mem_gib,
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(), "numpy": np.__version__,
        "numba": numba.__version__, "scipy": scipy.__version__,
        "numba_threading_layer": _threading_layer(),
        "c_compiler": cc_version,
    }


def cpu_busy(seconds: float = 0.5) -> float | None:
    """Fraction of all CPUs busy over ``seconds`` [-], from ``/proc/stat`` (None elsewhere).

    Taken while this process is idle, it is the load of *other* processes: timings taken
    beside them are disturbed, and a parallel efficiency cannot be measured on a busy
    machine."""
    def snap():
        f = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
        v = [int(x) for x in f]
        idle = v[3] + (v[4] if len(v) > 4 else 0)
        return sum(v), idle
    try:
        t0, i0 = snap()
        time.sleep(seconds)
        t1, i1 = snap()
    except (OSError, ValueError, IndexError):
        return None
    return None if t1 == t0 else 1.0 - (i1 - i0) / (t1 - t0)


def _cpu_snap():
    """``(all CPUs' total, busy jiffies, this process's CPU seconds)``, or None."""
    try:
        import resource
        f = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except (OSError, ValueError, IndexError, ImportError):
        return None
    total = sum(f[:8])
    ours = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        ru = resource.getrusage(who)
        ours += ru.ru_utime + ru.ru_stime
    return total, total - f[3] - f[4], ours


def others_since(snap) -> float | None:
    """Share of all CPUs that *other* processes kept busy since ``snap`` [-].

    ``/proc/stat`` counts every CPU's busy time; this process's own CPU time (and its
    finished children's) is subtracted.  Timings taken beside other work are disturbed,
    the parallel efficiency most of all."""
    now = _cpu_snap()
    if snap is None or now is None or now[0] <= snap[0]:
        return None
    ours = (now[2] - snap[2]) * os.sysconf("SC_CLK_TCK")
    return max(0.0, min(1.0, (now[1] - snap[1] - ours) / (now[0] - snap[0])))


def _threading_layer():
    import numba
    try:
        return numba.threading_layer()
    except ValueError:
        return None


def workload(n: int, dt: float = DT_S, interleave: bool = True):
    """``n`` impact rows, half lab/WF 34 at 3-10 m/s, half MML/Mars DEM at 40-60 m/s."""
    import penrisk
    from penrisk.presets import LAB, MARS_DEM, MML, WF34
    from penrisk.rows import on_fixed_step
    from penrisk.simulate import rows_from_table

    n_lab = max(1, n // 2)
    n_mml = max(1, n - n_lab)
    lab = rows_from_table({"v0_mps": np.linspace(*LAB_V0, n_lab)}, penrisk.Impact(LAB, WF34, 5.0))
    mml = rows_from_table({"v0_mps": np.linspace(*MML_V0, n_mml)}, penrisk.Impact(MML, MARS_DEM, 50.0))
    # A fixed step (no tolerance): what the kernel, C and NumPy are compared at.
    lab, mml = on_fixed_step(lab, dt), on_fixed_step(mml, dt)
    if interleave:
        rows = np.empty((n_lab + n_mml, lab.shape[1]))
        k = min(n_lab, n_mml)
        rows[0:2 * k:2] = lab[:k]
        rows[1:2 * k:2] = mml[:k]
        rows[2 * k:] = lab[k:] if n_lab > n_mml else mml[k:]
    else:
        rows = np.vstack([lab, mml])
    return rows, lab, mml


class _Kernel:
    """``run_batch`` on ``penrisk.BASELINE.kernel`` (or a variant's) without the Python API."""

    def __init__(self, module):
        self.module = module

    def run(self, rows, t_max=T_MAX_S):
        from penrisk.core.layout import N_OUTPUTS, N_TRACE
        out = np.empty((len(rows), N_OUTPUTS))
        self.module.run_batch(rows, float(t_max), np.full(len(rows), -1, dtype=np.int64),
                              np.zeros((0, 1, N_TRACE)), 1, out, np.zeros(0, dtype=np.int64))
        return out

    def run_serial(self, rows, t_max=T_MAX_S):
        from penrisk.core.layout import N_OUTPUTS
        out = np.empty((len(rows), N_OUTPUTS))
        self.module.run_serial(rows, float(t_max), out)
        return out


def _with_dt(rows, dt):
    """A copy of ``rows`` on the fixed step ``dt``."""
    from penrisk.rows import on_fixed_step
    return on_fixed_step(rows, dt)


# ---------------------------------------------------------------- solve_ivp

def _impact_of_row(row):
    """An :class:`~penrisk.Impact` equal to a workload row (lab or MML preset + v0)."""
    import penrisk
    from penrisk.core.layout import V0
    from penrisk.presets import LAB, MARS_DEM, MML, WF34
    v0 = float(row[V0])
    if v0 >= MML_V0[0] - 1e-9 and v0 <= MML_V0[1] + 1e-9:
        return penrisk.Impact(MML, MARS_DEM, v0)
    return penrisk.Impact(LAB, WF34, v0)


def scipy_depth(impact, rtol: float, atol: float) -> tuple[float, int]:
    """Depth [m] and RHS evaluations of one impact by ``solve_ivp(method="RK23")``.

    The right-hand side and events are those of :mod:`penrisk.reference.scipy_model` (the
    same docs/model/baseline.md baseline); only the depth is extracted (largest ``z`` at a turning point
    of the primary, or the final ``z`` if it is still moving down).
    """
    from penrisk.reference.scipy_model import depth_of, integrate

    k, sol = integrate(impact, method="RK23", rtol=rtol, atol=atol)
    return depth_of(k, sol), int(sol.nfev)


def _scipy_block(acc_sets, kernel_err, reps, progress, rtols=None, time_reps=3):
    """Search the tolerance per preset (over ``rtols``, default :data:`RTOLS`), then time
    solve_ivp at the one kept (best of ``time_reps``)."""
    res = {}
    for name, (rows, ref) in acc_sets.items():
        impacts = [_impact_of_row(r) for r in rows]
        tried = []
        chosen = None
        for rtol in (RTOLS if rtols is None else rtols):
            atol = rtol * ATOL_PER_RTOL
            t0 = time.perf_counter()
            out = [scipy_depth(i, rtol, atol) for i in impacts]
            wall = time.perf_counter() - t0
            err = float(np.max(np.abs(np.array([d for d, _ in out]) - ref)))
            tried.append({"rtol": rtol, "atol": atol, "depth_error_m": err,
                          "us_per_impact_single_run": wall / len(impacts) * 1e6,
                          "rhs_evals_per_impact": float(np.mean([n for _, n in out]))})
            progress(f"  solve_ivp {name}: rtol {rtol:.0e} depth error {err:.2e} m "
                     f"(kernel {kernel_err[name]:.2e} m)")
            if err <= kernel_err[name]:
                chosen = tried[-1]
                break
        equal = chosen is not None
        if chosen is None:
            chosen = min(tried, key=lambda d: d["depth_error_m"])
        rtol, atol = chosen["rtol"], chosen["atol"]
        t, _ = _best(lambda: [scipy_depth(i, rtol, atol) for i in impacts], reps=time_reps)
        res[name] = {"rtol": rtol, "atol": atol, "depth_error_m": chosen["depth_error_m"],
                     "reached_kernel_accuracy": equal, "us_per_impact": t / len(impacts) * 1e6,
                     "n_impacts": len(impacts), "search": tried}
    return res


# ---------------------------------------------------------------- subprocess probes

_MEMORY_SCRIPT = textwrap.dedent("""
    import json, resource, sys, time, tracemalloc
    import numpy as np
    import penrisk
    from penrisk.presets import MML, MARS_DEM
    n, dt = int(sys.argv[1]), float(sys.argv[2])
    base = penrisk.Impact(MML, MARS_DEM, 50.0, solver=penrisk.Solver(dt_s=dt))
    penrisk.simulate_batch({"v0_mps": np.array([50.0])}, base=base)  # load the kernel
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    t0 = time.perf_counter()
    out = penrisk.simulate_batch({"v0_mps": np.linspace(40.0, 60.0, n)}, base=base)
    wall = time.perf_counter() - t0
    cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out_bytes = int(out.nbytes)
    print(json.dumps({"n": n, "dt": dt, "traced_peak_bytes": peak, "maxrss_kib_before": rss0,
                      "maxrss_kib_after": rss1, "output_bytes": out_bytes, "wall_s": wall,
                      "steps": int(out["n_steps"].sum())}))
""")


def _memory_probe(n, dt=DT_S, timeout=3600):
    proc = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, str(n), repr(dt)],
                          capture_output=True, text=True, env=_env(), timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"memory probe failed: {proc.stderr.strip()[-800:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


_START_SCRIPT = textwrap.dedent("""
    import time
    import penrisk.cli
    try:
        penrisk.cli.build_parser()  # imports every subcommand module, as `penrisk` does
        what = "parser"
    except Exception:  # a subcommand module is missing: import the simulate path only
        import penrisk.cli.simulate, penrisk.inputs
        what = "simulate module"
    import penrisk
    penrisk.BASELINE.kernel
    print(what, repr(time.time()))
""")


def _cli_start(progress):
    """Warm start of ``penrisk simulate`` (second of two runs) and time to the first impact."""
    env = _env()
    cmd = [sys.executable, "-m", "penrisk", "simulate", "--probe", "lab", "--soil", "wf34",
           "--v0", "9.6"]
    res = {"command": "penrisk simulate --probe lab --soil wf34 --v0 9.6"}
    walls = []
    ok = True
    for _ in range(2):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        walls.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            ok = False
            res["error"] = (proc.stderr or proc.stdout).strip()[-400:]
            break
    if not ok:
        # The simulate command is not usable here: time the Python API instead.
        res["command"] = ("python -c 'import penrisk; penrisk.simulate(penrisk.Impact("
                          "penrisk.presets.LAB, penrisk.presets.WF34, 9.6))'")
        code = ("import penrisk; penrisk.simulate(penrisk.Impact(penrisk.presets.LAB, "
                "penrisk.presets.WF34, 9.6))")
        walls = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                           env=env, timeout=600)
            walls.append(time.perf_counter() - t0)
    res["first_s"], res["warm_s"] = walls[0], walls[-1]
    # Time from process launch to the point where the first impact would run: every CLI
    # module imported, the parser built and the kernel loaded.
    t0 = time.time()
    proc = subprocess.run([sys.executable, "-c", _START_SCRIPT], capture_output=True, text=True,
                          env=env, timeout=600)
    if proc.returncode == 0:
        what, stamp = proc.stdout.strip().splitlines()[-1].rsplit(" ", 1)
        res["to_first_impact_s"] = float(stamp) - t0
        res["to_first_impact_measured"] = (
            "process launch to: penrisk.cli imported, " + what + " built/imported, "
            "penrisk.BASELINE.kernel loaded (the point where the first impact runs)")
    else:
        res["to_first_impact_s"] = None
        res["to_first_impact_error"] = proc.stderr.strip()[-400:]
    progress(f"  CLI: {res['command']}: {res['warm_s']:.2f} s warm "
             f"(first {res['first_s']:.2f} s), to first impact {res['to_first_impact_s']}")
    return res


# ---------------------------------------------------------------- the benchmark

def run_bench(quick: bool = False, *, _n_impacts: int | None = None, progress=None) -> dict:
    """Run every measurement of issue 5 and return them as a JSON-ready dict.

    Parameters
    ----------
    quick : fewer impacts (still enough that call overhead does not show), the same
        accuracy for every method; the 10^6-impact memory figure is extrapolated from 10^5
    _n_impacts : private size knob for tests: this many impacts per workload, one accuracy
        impact per preset, a small memory probe (figures are then not meaningful)
    progress : callable taking a line of text, for progress reports (default: silent)
    """
    import numba

    import penrisk
    from penrisk.bench import c_reference
    from penrisk.bench.numpy_rk23 import run_numpy
    from penrisk.core.layout import O_DEPTH, O_NSTEPS

    say = progress or (lambda s: None)
    size = dict(SIZES[bool(quick)])
    tiny = _n_impacts is not None
    if tiny:
        size = dict(n_kernel=int(_n_impacts), n_numpy=int(_n_impacts), n_acc=1, reps=3,
                    n_memory=max(1000, int(_n_impacts)))
    reps = size["reps"]
    threads = int(numba.config.NUMBA_NUM_THREADS)
    t_start = time.perf_counter()
    busy_before = cpu_busy()
    result: dict = {"quick": bool(quick), "threads": threads}
    result["workload"] = {
        "lab": f"preset lab (test penetrator) on wf34 (WF 34 sand), v0 {LAB_V0[0]}-{LAB_V0[1]} m/s",
        "mml": f"preset mml (Micro Mars Lander) on mars-dem, v0 {MML_V0[0]}-{MML_V0[1]} m/s",
        "dt_s": DT_S, "n_kernel": size["n_kernel"], "n_numpy": size["n_numpy"],
        "n_accuracy_per_preset": size["n_acc"], "order": "lab and mml rows interleaved",
    }

    kmod = penrisk.BASELINE.kernel
    K = _Kernel(kmod)
    rows, lab_rows, mml_rows = workload(size["n_kernel"])
    say(f"workload: {len(rows)} impacts, {threads} threads")

    # Warm-up: load (or compile) the kernel, touch every array once.
    numba.set_num_threads(threads)
    K.run(rows[:4])
    K.run_serial(rows[:4])

    # Other processes on the machine disturb every timing, the parallel one most: wait a
    # little for a quiet moment before the kernel's timings (and say if there was none).
    # (tiny, the tests' size, does not wait: its timings mean nothing, and under pytest-xdist
    # another worker keeps the machine busy for the whole wait)
    waited, quiet = _wait_quiet(0.0 if tiny else (20.0 if quick else 60.0))
    result["machine_wait_for_quiet_s"] = waited
    if not quiet:
        say(f"warning: the machine stayed busy with other processes for {waited:.0f} s; "
            f"timing anyway")
    loads = {}
    snap = _cpu_snap()
    # ---- 1. kernel on one thread and on all threads, and the plain C loop
    c = c_reference.load()
    cres = {"available": c.available, "command": c.command, "reason": c.reason or None}
    if c.available:
        c.run_rows(rows[:4])
    try:
        # Kernel on one thread, on all threads and C alternate in rounds, so that a burst
        # of other work hits them alike and the best of each comes from quiet moments.
        fns = {"k1": (1, lambda: K.run(rows)), "kn": (threads, lambda: K.run(rows))}
        if c.available:
            fns["c"] = (1, lambda: c.run_rows(rows))
        best = _best_rounds(fns, max(reps, 8))
        (t1, out1), (tn, outn) = best["k1"], best["kn"]
        sorted_rows = np.vstack([lab_rows, mml_rows])
        sb = _best_rounds({"k1": (1, lambda: K.run(sorted_rows)),
                           "kn": (threads, lambda: K.run(sorted_rows))}, 3)
        t1_sorted, tn_sorted = sb["k1"][0], sb["kn"][0]
        numba.set_num_threads(1)
        t_serial, _ = _best(lambda: K.run_serial(rows), reps)
        t_lab1, out_lab = _best(lambda: K.run(lab_rows), reps)
        t_mml1, out_mml = _best(lambda: K.run(mml_rows), reps)
    finally:
        numba.set_num_threads(threads)
    steps = float(out1[:, O_NSTEPS].sum())
    k1 = {
        "ns_per_step": t1 / steps * 1e9, "us_per_impact": t1 / len(rows) * 1e6,
        "run_serial_ns_per_step": t_serial / steps * 1e9,
        "lanes": int(kmod.LANES),
        "steps_per_impact": steps / len(rows),
        "lab_us_per_impact": t_lab1 / len(lab_rows) * 1e6,
        "mml_us_per_impact": t_mml1 / len(mml_rows) * 1e6,
        "lab_steps_per_impact": float(out_lab[:, O_NSTEPS].mean()),
        "mml_steps_per_impact": float(out_mml[:, O_NSTEPS].mean()),
    }
    kn = {"ns_per_step": tn / steps * 1e9, "us_per_impact": tn / len(rows) * 1e6}
    eff = t1 / (threads * tn)
    result["kernel"] = {"one_thread": k1, "all_threads": kn, "parallel_efficiency": eff,
                        "parallel_efficiency_sorted_batch": t1_sorted / (threads * tn_sorted),
                        "steps_total": steps,
                        "same_results_on_1_and_all_threads": bool(
                            np.array_equal(out1, outn, equal_nan=True))}
    say(f"kernel: {k1['ns_per_step']:.1f} ns/step on 1 thread, {kn['ns_per_step']:.1f} on "
        f"{threads}, efficiency {eff:.0%}")
    if c.available:
        tc, outc = best["c"]
        cres.update({
            "ns_per_step": tc / steps * 1e9, "us_per_impact": tc / len(rows) * 1e6,
            "max_depth_diff_vs_kernel_m": float(np.max(np.abs(outc[:, O_DEPTH] - out1[:, O_DEPTH]))),
            "n_steps_equal": bool(np.array_equal(outc[:, O_NSTEPS], out1[:, O_NSTEPS])),
        })
        cres["kernel_over_c"] = k1["ns_per_step"] / cres["ns_per_step"]
        say(f"C -O3: {cres['ns_per_step']:.1f} ns/step, kernel/C {cres['kernel_over_c']:.2f}")
    else:
        say(f"C loop skipped: {c.reason}")
    result["c"] = cres

    loads["kernel"] = others_since(snap)
    snap = _cpu_snap()
    # ---- NumPy, vectorised over a batch
    np_rows, _, _ = workload(size["n_numpy"])
    run_numpy(np_rows[:2], T_MAX_S)
    # (tiny, the tests' size: one run; each costs about a second whatever the batch, the
    # Python overhead of 13000 steps)
    tnp, onp = _best(lambda: run_numpy(np_rows, T_MAX_S), 1 if tiny else 3)
    np_steps = float(onp["n_steps"].sum())
    # Peak memory of the NumPy version: every impact is running at the start, so a run cut
    # after 200 steps reaches the same peak as the full one.
    tracemalloc.start()
    run_numpy(np_rows, 200 * DT_S)
    _, np_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    result["numpy"] = {"us_per_impact": tnp / len(np_rows) * 1e6,
                       "ns_per_impact_step": tnp / np_steps * 1e9, "n_impacts": len(np_rows),
                       "tracemalloc_peak_bytes": int(np_peak),
                       "tracemalloc_peak_bytes_per_impact": np_peak / len(np_rows)}
    say(f"numpy: {result['numpy']['us_per_impact']:.0f} us/impact "
        f"({result['numpy']['ns_per_impact_step']:.0f} ns per impact-step)")

    loads["numpy"] = others_since(snap)
    # ---- accuracy against the fine-step kernel
    acc_sets = {}
    errs = {"kernel": {}, "c": {}, "numpy": {}}
    n_acc = size["n_acc"]
    _, lab_acc, mml_acc = workload(2 * n_acc)
    for name, sub in (("lab", lab_acc), ("mml", mml_acc)):
        ref = K.run(_with_dt(sub, DT_FINE_S))[:, O_DEPTH]
        acc_sets[name] = (sub, ref)
        errs["kernel"][name] = float(np.max(np.abs(K.run(sub)[:, O_DEPTH] - ref)))
        errs["numpy"][name] = float(np.max(np.abs(run_numpy(sub, T_MAX_S)["depth_m"] - ref)))
        if c.available:
            errs["c"][name] = float(np.max(np.abs(c.run_rows(sub)[:, O_DEPTH] - ref)))
    say(f"depth error at dt=1e-5 s: lab {errs['kernel']['lab']:.2e} m, "
        f"mml {errs['kernel']['mml']:.2e} m")

    snap = _cpu_snap()
    # ---- 2. solve_ivp at the same depth accuracy
    # tiny (the tests' size) searches the coarser half of the tolerances, timed once: the
    # finest solve_ivp runs take seconds an impact, and the tests check the keys, not speed
    sres = _scipy_block(acc_sets, errs["kernel"], reps, say,
                        rtols=RTOLS[:5] if tiny else None, time_reps=1 if tiny else 3)
    scipy_us = float(np.mean([sres[n]["us_per_impact"] for n in sres]))
    errs["scipy"] = {n: sres[n]["depth_error_m"] for n in sres}
    result["scipy"] = {"us_per_impact": scipy_us, "per_preset": sres,
                       "reached_kernel_accuracy": all(s["reached_kernel_accuracy"]
                                                      for s in sres.values())}
    result["accuracy"] = {"reference": f"kernel at dt = {DT_FINE_S:g} s", "per_preset": errs}
    depth_error = {m: (max(v.values()) if v else None) for m, v in errs.items()}

    loads["scipy"] = others_since(snap)
    snap = _cpu_snap()
    # ---- effects: the baseline with one effect switched on
    model = penrisk.Model(["depth_hardening"])
    eff_rows = np.hstack([rows, np.tile(np.asarray(model.param_initial, float), (len(rows), 1))])
    KE = _Kernel(model.kernel)
    KE.run(eff_rows[:4])
    ce = c_reference.load("depth_hardening") if c.available else None
    fns = {"ke": (1, lambda: KE.run(eff_rows)), "kb": (1, lambda: K.run(rows))}
    if ce is not None and ce.available:
        ce.run_rows(eff_rows[:4])
        fns["ce"] = (1, lambda: ce.run_rows(eff_rows))
        fns["cb"] = (1, lambda: c.run_rows(rows))
    try:
        best = _best_rounds(fns, reps)  # the variant, the baseline and C, alternately
    finally:
        numba.set_num_threads(threads)
    (te, oute), (tb, _) = best["ke"], best["kb"]
    e_steps = float(oute[:, O_NSTEPS].sum())
    e_ns = te / e_steps * 1e9
    b_ns = tb / steps * 1e9
    eres = {
        "model": model.name, "ns_per_step_1thread": e_ns, "baseline_ns_per_step_1thread": b_ns,
        "extra_ns_per_step": e_ns - b_ns, "ratio": e_ns / b_ns,
        "note": "depth_hardening adds, per stage evaluation (3 per step), two factors "
                "1 + z/h and two series stiffnesses f k_s / (f + k_s): four divisions",
    }
    # The same effect's arithmetic in plain C: what "only its arithmetic" costs here.
    if "ce" in best:
        (tce, outce), (tcb, _) = best["ce"], best["cb"]
        eres.update({
            "c_ns_per_step": tce / e_steps * 1e9, "c_baseline_ns_per_step": tcb / steps * 1e9,
            "c_max_depth_diff_vs_kernel_m": float(np.max(np.abs(outce[:, O_DEPTH] - oute[:, O_DEPTH]))),
        })
        eres["c_extra_ns_per_step"] = eres["c_ns_per_step"] - eres["c_baseline_ns_per_step"]
        eres["kernel_over_c"] = e_ns / eres["c_ns_per_step"]
    result["effects"] = eres
    say(f"effect {model.name}: {e_ns:.1f} ns/step (baseline {b_ns:.1f})"
        + (f", C {eres['c_ns_per_step']:.1f} (C baseline {eres['c_baseline_ns_per_step']:.1f})"
           if "c_ns_per_step" in eres else ""))

    loads["effects"] = others_since(snap)
    snap = _cpu_snap()
    # ---- steps chosen by the accuracy asked for
    result["step_control"] = _step_control_block(K, lab_rows, mml_rows, reps, quick, tiny, say)

    loads["step_control"] = others_since(snap)
    snap = _cpu_snap()
    # ---- layered ground: a one-layer profile's step against a homogeneous one
    result["profile"] = _profile_block(mml_rows, reps, say)
    loads["profile"] = others_since(snap)
    snap = _cpu_snap()
    # ---- off-vertical impacts: a planar step against a vertical one
    result["planar"] = _planar_block(mml_rows, reps, tiny, say)
    loads["planar"] = others_since(snap)
    # ---- memory for a 10^6-impact batch, and no memory proportional to impacts x steps
    result["memory"] = _memory_block(size["n_memory"], quick or tiny, say)

    # ---- warm CLI start
    result["cli"] = _cli_start(say)

    # ---- the figures issue 5 names, and the targets
    result["machine"] = machine_info()  # after a parallel run: the threading layer is known
    result["machine"]["other_load_before"] = busy_before
    result["machine"]["other_load_during"] = loads
    busy = max([b for b in (busy_before, *loads.values()) if b is not None] or [0.0])
    result["machine"]["disturbed"] = busy > 0.1
    if result["machine"]["disturbed"]:
        say(f"warning: other processes kept {busy:.0%} of the CPUs busy: timings are "
            f"disturbed, the parallel efficiency most of all; rerun on a quiet machine")
    result.update({
        "kernel_ns_per_step_1thread": k1["ns_per_step"],
        "kernel_ns_per_step_all_threads": kn["ns_per_step"],
        "kernel_us_per_impact_1thread": k1["us_per_impact"],
        "kernel_us_per_impact_all_threads": kn["us_per_impact"],
        "c_ns_per_step": cres.get("ns_per_step"),
        "scipy_us_per_impact": scipy_us,
        "numpy_us_per_impact": result["numpy"]["us_per_impact"],
        "parallel_efficiency": eff,
        "depth_error_m": depth_error,
        # issue 13: steps chosen by the accuracy asked for
        "steps_per_impact_mml": result["step_control"]["mml_default"]["steps_per_impact"],
        "steps_per_impact_mml_campaign": result["step_control"]["mml_campaign"]["steps_per_impact"],
        "campaign_1e6_s": result["step_control"]["campaign"]["campaign_1e6_s"],
        # issue 10: layered ground
        "profile_ns_per_step_1thread": result["profile"]["ns_per_step_1thread"],
        # issue 11: off-vertical impacts
        "planar_ns_per_step_1thread": result["planar"]["ns_per_step_1thread"],
        "planar_scalar_ns_per_step_1thread": result["planar"]["scalar_ns_per_step_1thread"],
        "peak_memory": {
            "numpy_tracemalloc_peak_bytes": int(np_peak),
            "batch_1e6_bytes": result["memory"]["bytes_for_1e6"],
            "process_maxrss_kib": _maxrss_kib(),
        },
    })
    result["ratios"] = {
        "kernel_over_c_per_step": cres.get("kernel_over_c"),
        "scipy_over_kernel_per_impact": scipy_us / k1["us_per_impact"],
        "numpy_over_kernel_per_impact": result["numpy"]["us_per_impact"] / k1["us_per_impact"],
        "one_over_all_threads": t1 / tn,
        "profile_over_homogeneous_per_step": result["profile"]["over_homogeneous"],
        "planar_over_vertical_per_step": result["planar"]["over_vertical"],
    }
    result["targets"] = _targets(result)
    result["wall_s"] = time.perf_counter() - t_start
    return result


def _maxrss_kib():
    try:
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    except ImportError:  # not on this platform
        return None


def _profile_block(mml_rows, reps, say):
    """The MML workload (fixed step) on a 5 cm duricrust over the DEM Mars sand, against
    the same impacts on the homogeneous sand: ns per RK23 step on one thread, timed in
    alternating rounds.  Every impact crosses the boundary, and its 900-odd-thousand steps
    all run through the profile's force laws."""
    import numba

    import penrisk
    from penrisk.core.layout import INPUTS, N_INPUTS, O_NSTEPS
    from penrisk.parameters import Layer
    from penrisk.presets import DURICRUST, MARS_DEM, MML
    from penrisk.rows import profile_columns

    impact = penrisk.Impact(MML, MARS_DEM, 50.0, layers=(Layer(0.05, DURICRUST),))
    model = penrisk.BASELINE.for_impact(impact)
    extra = np.array(profile_columns(impact))
    rows = np.hstack([mml_rows[:, :N_INPUTS], np.broadcast_to(extra, (len(mml_rows), len(extra)))])
    rows = np.ascontiguousarray(rows)
    assert rows.shape[1] == len(model.column_names) and len(INPUTS) == N_INPUTS
    Kh, Kp = _Kernel(penrisk.BASELINE.kernel), _Kernel(model.kernel)
    Kh.run(mml_rows[:4])
    Kp.run(rows[:4])
    threads = int(numba.config.NUMBA_NUM_THREADS)
    try:
        best = _best_rounds({"homogeneous": (1, lambda: Kh.run(mml_rows)),
                             "profile": (1, lambda: Kp.run(rows))}, max(reps, 5))
    finally:
        numba.set_num_threads(threads)
    (th, oh), (tp, op) = best["homogeneous"], best["profile"]
    ns_h = th / float(oh[:, O_NSTEPS].sum()) * 1e9
    ns_p = tp / float(op[:, O_NSTEPS].sum()) * 1e9
    out = {"workload": "mml on 0.05 m duricrust over mars-dem, fixed 1e-5 s",
           "n_impacts": len(rows), "ns_per_step_1thread": ns_p,
           "homogeneous_ns_per_step_1thread": ns_h, "over_homogeneous": ns_p / ns_h}
    say(f"profile: {ns_p:.1f} ns/step on a one-layer profile, {ns_h:.1f} homogeneous "
        f"({ns_p / ns_h:.2f}x)")
    return out


def _planar_block(mml_rows, reps, tiny, say):
    """The MML workload (fixed step) off vertical, 10 degrees of path and 5 of attack, on
    the planar model's lanes (penrisk.core.planar_lanes), against the same impacts
    vertical on the kernel: ns per RK23 step on one thread, timed in alternating rounds;
    and the planar scalar loop on a tenth of them, which runs what the lanes do not
    (step control, layers, rocks on the nose, effects)."""
    import numba

    import penrisk
    from penrisk.core import planar as planar_core
    from penrisk.core.layout import O_NSTEPS
    from penrisk.planar import LANES_MIN, params_from_rows, run_planar_rows
    from penrisk.presets import MARS_DEM

    rows = mml_rows[: (LANES_MIN if tiny else 1000)]
    # at least a lane set (below one the scalar loop runs them): a tiny workload's rows
    # over again
    rows = np.ascontiguousarray(np.resize(rows, (max(len(rows), LANES_MIN), rows.shape[1])))
    params = params_from_rows(rows, {"path_angle_deg": 10.0, "attack_deg": 5.0},
                              np.full(len(rows), MARS_DEM.phi_deg), t_max_s=T_MAX_S)
    K = _Kernel(penrisk.BASELINE.kernel)
    K.run(rows[:4])
    run_planar_rows(params[:LANES_MIN], parallel=False)  # the lanes (compiled or loaded)
    run_planar_rows(params[:2], parallel=False)  # the scalar loop (below a lane set)
    threads = int(numba.config.NUMBA_NUM_THREADS)
    few = np.ascontiguousarray(params[: max(2, len(params) // 10)])
    empty = np.zeros((0, planar_core.N_PLANAR_TRACE))
    scalar_loop = penrisk.BASELINE.planar.integrate

    def scalar():
        out = np.zeros((len(few), planar_core.N_PLANAR_OUTPUTS))
        for i in range(len(few)):
            scalar_loop(few[i], out[i], empty, 0)
        return {"n_steps": out[:, planar_core.O_NSTEPS]}

    try:
        best = _best_rounds({"vertical": (1, lambda: K.run(rows)),
                             "planar": (1, lambda: run_planar_rows(params, parallel=False))},
                            1 if tiny else max(reps, 3))
        ts, os_ = _best_rounds({"scalar": (1, scalar)}, 1)["scalar"]
    finally:
        numba.set_num_threads(threads)
    (tv, ov), (tp, op) = best["vertical"], best["planar"]
    ns_v = tv / float(ov[:, O_NSTEPS].sum()) * 1e9
    ns_p = tp / float(op["n_steps"].sum()) * 1e9
    ns_s = ts / float(os_["n_steps"].sum()) * 1e9
    out = {"workload": "mml, path 10 deg, attack 5 deg, fixed 1e-5 s", "n_impacts": len(rows),
           "ns_per_step_1thread": ns_p, "vertical_ns_per_step_1thread": ns_v,
           "over_vertical": ns_p / ns_v, "scalar_ns_per_step_1thread": ns_s}
    say(f"planar: {ns_p:.1f} ns/step off vertical on lanes ({ns_s:.1f} on the scalar loop), "
        f"{ns_v:.1f} vertical ({ns_p / ns_v:.1f}x)")
    return out


def _step_control_block(K, lab_rows, mml_rows, reps, quick, tiny, say):
    """The step control (issue 13): each workload at fixed 1e-5 s and at its tolerances,
    its accuracy against dt = 1e-6 s on a subsample, and the shipped 10^6-sample Mars
    campaign end to end."""
    from penrisk.core.layout import DEPTH_TOL, O_DEPTH, O_NOSE_G, O_NREJ, O_NSTEPS, O_PAYLOAD_G
    from penrisk.core.layout import O_TOL_MISSED, PEAK_TOL

    def controlled(rows, depth_tol, peak_tol):
        r = np.array(rows, copy=True)
        r[:, DEPTH_TOL] = depth_tol
        r[:, PEAK_TOL] = peak_tol
        return r

    n_acc = 8 if tiny else (64 if quick else 256)
    res = {"tolerances": {f"{n}": {"depth_tol_m": d, "peak_rel_tol": p}
                          for n, (d, p) in STEP_CONTROL_CASES.items()},
           "accuracy_reference": f"the same impacts at a fixed dt = {DT_FINE_S:g} s",
           "accuracy_impacts_per_case": n_acc}
    for case, (depth_tol, peak_tol) in STEP_CONTROL_CASES.items():
        wrows = mml_rows if case.startswith("mml") else lab_rows
        fixed = _with_dt(wrows, DT_S)
        ctrl = controlled(wrows, depth_tol, peak_tol)
        best = _best_rounds({"fixed": (1, lambda: K.run(fixed)),
                             "ctrl": (1, lambda: K.run(ctrl))}, reps)
        (t_fixed, o_fixed), (t_ctrl, o_ctrl) = best["fixed"], best["ctrl"]
        tried = float((o_ctrl[:, O_NSTEPS] + o_ctrl[:, O_NREJ]).sum())
        # accuracy: a spread subsample against the fine fixed step
        pick = np.linspace(0, len(wrows) - 1, min(n_acc, len(wrows))).astype(int)
        ref = K.run(_with_dt(wrows[pick], DT_FINE_S))
        got = K.run(controlled(wrows[pick], depth_tol, peak_tol))
        depth_err = float(np.max(np.abs(got[:, O_DEPTH] - ref[:, O_DEPTH])))
        peak_err = float(max(np.max(np.abs(got[:, O] / ref[:, O] - 1.0))
                             for O in (O_PAYLOAD_G, O_NOSE_G)))
        d = {"depth_tol_m": depth_tol, "peak_rel_tol": peak_tol,
             "fixed_us_per_impact": t_fixed / len(wrows) * 1e6,
             "controlled_us_per_impact": t_ctrl / len(wrows) * 1e6,
             "speedup": t_fixed / t_ctrl,
             "steps_per_impact_fixed": float(o_fixed[:, O_NSTEPS].mean()),
             "steps_per_impact": float(o_ctrl[:, O_NSTEPS].mean()),
             "rejected_per_impact": float(o_ctrl[:, O_NREJ].mean()),
             "ns_per_step_tried": t_ctrl / tried * 1e9,
             "tolerance_missed": int(o_ctrl[:, O_TOL_MISSED].sum()),
             "max_depth_error_m": depth_err, "max_peak_rel_error": peak_err,
             "meets_tolerances": bool(depth_err <= depth_tol and peak_err <= peak_tol)}
        res[case] = d
        say(f"step control {case} (depth {depth_tol:g} m, peaks {peak_tol:.0%}): "
            f"{d['steps_per_impact']:.0f} steps (+{d['rejected_per_impact']:.0f} retried) vs "
            f"{d['steps_per_impact_fixed']:.0f} at 1e-5 s, x{d['speedup']:.1f}; errors "
            f"{depth_err:.1e} m, {peak_err:.2%}")
    res["campaign"] = _campaign_1e6(quick or tiny, tiny, say)
    return res


STEP_CONTROL_CASES = {
    "mml_default": (1e-5, 0.01),   # penrisk.Solver()'s tolerances
    "mml_campaign": (1e-4, 0.01),  # campaigns/mml_mars_reference.toml's
    "lab": (1e-5, 0.01),           # issue 13: "the lab workload ... at depth 1e-5 m and peaks 1 %"
}
"""``case: (depth_tol_m, peak_rel_tol)`` the step control is timed at."""
CAMPAIGN = "mml_mars_reference"


def extrapolate_to_1e6(times, noisy_sizes=False):
    """``(seconds for 10^6 samples, unreliable)`` from ``{samples: seconds}`` of one run (the
    measured time) or two (a line through them).

    Two runs whose larger one did not take longer give ``(nan, True)``: a campaign does not
    get cheaper with more samples, so such a pair measured something else (a compile, a
    busy machine).  ``noisy_sizes``: the tests' tiny sizes, whose start-up noise (imports,
    the kernel from the disk cache: +-0.5 s on a busy machine) can exceed the samples' own
    cost; there a falling line is taken as flat.
    """
    if len(times) == 1:
        return float(next(iter(times.values()))), False
    (n1, t1), (n2, t2) = sorted(times.items())
    per = (t2 - t1) / (n2 - n1)
    if per <= 0.0:
        if not noisy_sizes:
            return math.nan, True
        per = 0.0
    return t2 + per * (1_000_000 - n2), False


def timed_rounds(run, sizes, rounds: int) -> dict:
    """``{size: [seconds, ...]}``: ``run(size)`` for every size, ``rounds`` times over, the
    rounds interleaved (``a, b, a, b``), so that a slow spell of the machine falls on one
    run of each size at most rather than on every run of one."""
    times = {n: [] for n in sizes}
    for _ in range(rounds):
        for n in sizes:
            times[n].append(run(n))
    return times


def _campaign_1e6(extrapolate, tiny, say):
    """``penrisk run`` of the shipped Mars campaign at 10^6 samples, end to end (a fresh
    process: imports, the kernel from the disk cache, sampling, the runs, the netCDF
    file).  ``extrapolate``: two smaller runs instead, a line through them taken to 10^6.
    Each size is the best of two runs.  Beside each run's time, the cores it kept busy
    (its CPU time over its wall time, ``cores_busy``): a figure another process on the
    machine barely moves, which says how much of the run is one core's work alone."""
    import resource
    import tempfile

    sizes = (2_000, 10_000) if tiny else ((10_000, 100_000) if extrapolate else (1_000_000,))
    busy: dict[int, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        def run(n):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            # (--overwrite: the second round writes where the first did)
            subprocess.run([sys.executable, "-m", "penrisk", "run", CAMPAIGN, "-o",
                            str(Path(tmp) / f"c{n}.nc"), "--samples", str(n), "--quiet",
                            "--overwrite"],
                           check=True, env=_env(), stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            busy.setdefault(n, []).append(cpu / wall)  # (and the untimed first run's)
            return wall

        # An untimed run first, with enough samples that every terrain runs: each terrain's
        # kernel variant (the layered ones too) is then in numba's disk cache.  Without it
        # the first timed run carried their compiles (86.8 s at 10^4 samples from a cold
        # cache), the line through the two runs sloped down, and 10^6 samples came out at
        # 14.5 s, a false pass.  (The tests' tiny sizes skip it: their first run compiles.)
        if not tiny:
            run(sizes[0] // 10)
        # Each size is timed twice, the rounds interleaved, and the faster of its two runs
        # taken: one slow run of 10^4 samples (another process on the machine for a few
        # seconds) tilts the line through the two sizes down, and at fec0013 it put the
        # 10^6 samples at 11.6 s, a false pass, where the campaign took 24-27 s end to end.
        rounds = timed_rounds(run, sizes, 2)
        times = {n: min(ts) for n, ts in rounds.items()}
    t_1e6, unreliable = extrapolate_to_1e6(times, noisy_sizes=tiny)
    # the cores busy in each size's faster run
    cores = {n: busy[n][-len(rounds[n]):][rounds[n].index(times[n])] for n in sizes}
    say(f"campaign {CAMPAIGN} at 10^6 samples: {t_1e6:.1f} s"
        + (f" (extrapolated from {', '.join(f'{n}: {t:.1f} s' for n, t in times.items())})"
           if len(sizes) > 1 else "")
        + f"; cores busy {', '.join(f'{cores[n]:.2f}' for n in sizes)}")
    return {"config": CAMPAIGN, "measured_s": {str(n): t for n, t in times.items()},
            "rounds_s": {str(n): ts for n, ts in rounds.items()},
            "cores_busy": {str(n): c for n, c in cores.items()},
            "campaign_1e6_s": t_1e6, "extrapolated": len(sizes) > 1,
            "unreliable": unreliable}


def _memory_block(n, extrapolate, say):
    from penrisk.core.layout import N_INPUTS, N_OUTPUTS
    small = min(10_000, n)
    a = _memory_probe(small, DT_S)
    b = _memory_probe(small, DT_S / 2)  # twice the steps: must not need more memory
    big = _memory_probe(n, DT_S)
    per_impact = big["traced_peak_bytes"] / big["n"]
    rss_per_impact = max(0, big["maxrss_kib_after"] - big["maxrss_kib_before"]) * 1024 / big["n"]
    per_1e6 = big["traced_peak_bytes"] * (1_000_000 / big["n"])
    io_bytes = 8 * (N_INPUTS + N_OUTPUTS)
    steps_per_impact = big["steps"] / big["n"]
    res = {
        "n_measured": big["n"], "extrapolated_to_1e6": bool(extrapolate and big["n"] < 1_000_000),
        "traced_peak_bytes": big["traced_peak_bytes"], "bytes_per_impact": per_impact,
        "maxrss_growth_bytes_per_impact": rss_per_impact,
        "bytes_for_1e6": per_1e6, "wall_s": big["wall_s"],
        "impacts_per_s_all_threads": big["n"] / big["wall_s"],
        "input_plus_output_bytes_per_impact": io_bytes,
        "bytes_per_impact_if_state_per_step_kept": 8 * 4 * steps_per_impact,
        "traced_peak_at_dt_over_2_vs_dt": b["traced_peak_bytes"] / a["traced_peak_bytes"],
    }
    say(f"memory: {per_impact:.0f} B per impact ({res['bytes_for_1e6'] / 2**20:.0f} MiB for "
        f"10^6{', extrapolated from %d' % big['n'] if res['extrapolated_to_1e6'] else ''}); "
        f"halving dt changes the peak by x{res['traced_peak_at_dt_over_2_vs_dt']:.3f}")
    return res


def _targets(r) -> list[dict]:
    """Each target of issue 5 with its figure, and whether it is met (None: not measured)."""
    out = []
    loads = r["machine"].get("other_load_during") or {}

    def add(name, value, target, met, unit="", note="", sections=()):
        busy = max([loads.get(k) or 0.0 for k in sections] or [0.0])
        disturbed = busy > 0.1
        if disturbed:
            note += (f" [disturbed: other processes used {busy:.0%} of the CPUs while this "
                     f"was measured]")
        out.append({"name": name, "value": value, "target": target, "unit": unit,
                    "met": (None if met is None else bool(met)), "note": note,
                    "disturbed": disturbed})

    c = r["c"]
    ratio = c.get("kernel_over_c")
    add("kernel ns/step on 1 thread vs plain C -O3", ratio, f"<= {TARGETS['c_ratio']}x",
        None if ratio is None else ratio <= TARGETS["c_ratio"], "x",
        f"kernel {r['kernel_ns_per_step_1thread']:.1f} ns, C "
        + (f"{c['ns_per_step']:.1f} ns" if c["available"] else f"skipped: {c['reason']}"),
        sections=("kernel",))
    sp = r["ratios"]["scipy_over_kernel_per_impact"]
    acc_ok = r["scipy"]["reached_kernel_accuracy"]
    add("speed-up per impact vs solve_ivp(RK23), equal depth accuracy", sp,
        f">= {TARGETS['scipy_speedup']:.0f}x", sp >= TARGETS["scipy_speedup"], "x",
        "rtol " + ", ".join(f"{n} {s['rtol']:.0e}" for n, s in r["scipy"]["per_preset"].items())
        + ("" if acc_ok else "; solve_ivp did not reach the kernel's accuracy at any rtol tried"),
        sections=("kernel", "scipy"))
    npx = r["ratios"]["numpy_over_kernel_per_impact"]
    add("speed-up per impact vs NumPy RK23 (1 thread each)", npx,
        f">= {TARGETS['numpy_speedup']:.0f}x", npx >= TARGETS["numpy_speedup"], "x",
        f"NumPy {r['numpy']['ns_per_impact_step']:.0f} ns per impact-step on "
        f"{r['numpy']['n_impacts']} impacts; kernel on {r['threads']} threads: "
        f"{r['numpy']['us_per_impact'] / r['kernel_us_per_impact_all_threads']:.3g}x; plain C: "
        + (f"{r['numpy']['us_per_impact'] / c['us_per_impact']:.3g}x" if c["available"]
           else "n/a"), sections=("kernel", "numpy"))
    add(f"parallel efficiency on {r['threads']} threads", r["parallel_efficiency"],
        f">= {TARGETS['parallel_efficiency']:.0%}",
        None if r["threads"] < 2 else r["parallel_efficiency"] >= TARGETS["parallel_efficiency"],
        "", "one thread only on this machine" if r["threads"] < 2 else
        f"a batch sorted by cost: {r['kernel']['parallel_efficiency_sorted_batch']:.0%}",
        sections=("kernel",))
    e = r["effects"]
    er = e.get("kernel_over_c")
    add(f"effects cost only their arithmetic ({e['model']} vs the same in C)", er,
        f"<= {TARGETS['c_ratio']}x, baseline too", None if er is None else
        (er <= TARGETS["c_ratio"] and ratio <= TARGETS["c_ratio"]), "x",
        f"{e['model']} adds {e['extra_ns_per_step']:+.1f} ns/step to the kernel "
        f"({e['ns_per_step_1thread']:.1f} ns/step)"
        + (f", {e['c_extra_ns_per_step']:+.1f} ns/step to C ({e['c_ns_per_step']:.1f})"
           if er is not None else "; no C compiler: not compared")
        + (f"; baseline kernel/C {ratio:.2f}x" if ratio is not None else ""),
        sections=("effects",))
    cli = r["cli"]
    first = cli.get("to_first_impact_s")
    add("warm CLI start, first impact included", cli["warm_s"],
        f"< {TARGETS['cli_start_s']:.0f} s", cli["warm_s"] < TARGETS["cli_start_s"], "s",
        f"`{cli['command']}`, second of two runs, whole command (an upper bound)"
        + (f"; imports + parser + kernel module: {first:.2f} s" if first is not None else ""))
    m = r["memory"]
    mem_ok = (m["bytes_per_impact"] <= 2 * m["input_plus_output_bytes_per_impact"]
              and m["traced_peak_at_dt_over_2_vs_dt"] < 1.05)
    add("memory for a 10^6-impact batch", m["bytes_for_1e6"] / 2**20,
        "inputs + outputs only", mem_ok, "MiB",
        f"{m['bytes_per_impact']:.0f} B/impact (inputs + outputs {m['input_plus_output_bytes_per_impact']} B;"
        f" keeping the state per step would be {m['bytes_per_impact_if_state_per_step_kept'] / 1024:.0f} KiB);"
        f" x{m['traced_peak_at_dt_over_2_vs_dt']:.2f} at dt/2"
        + (f"; extrapolated from {m['n_measured']}" if m["extrapolated_to_1e6"] else ""))
    sc = r["step_control"]
    camp = sc["campaign"]
    add(f"the 10^6-sample {camp['config']} campaign, end to end", camp["campaign_1e6_s"],
        f"< {TARGETS['campaign_1e6_s']:.0f} s",
        None if camp.get("unreliable") else camp["campaign_1e6_s"] < TARGETS["campaign_1e6_s"],
        "s", ("not measured: the larger run did not take longer, " if camp.get("unreliable")
              else "")
        + ("extrapolated from " + ", ".join(f"{n} samples {t:.1f} s" for n, t in
                                              camp["measured_s"].items())
              if camp["extrapolated"] else "measured")
        + (" (each the faster of two runs)"
           if any(len(ts) > 1 for ts in camp["rounds_s"].values()) else "")
        + f"; {sc['mml_campaign']['steps_per_impact']:.0f} steps per impact at its tolerances",
        sections=("step_control",))
    lab = sc["lab"]
    add("lab workload at depth 1e-5 m and peaks 1 %, vs fixed 1e-5 s", lab["speedup"],
        f">= {TARGETS['lab_speedup']:.0f}x", lab["speedup"] >= TARGETS["lab_speedup"], "x",
        f"{lab['steps_per_impact']:.0f} steps (+{lab['rejected_per_impact']:.0f} retried) vs "
        f"{lab['steps_per_impact_fixed']:.0f}", sections=("step_control",))
    pr = r["profile"]
    add("a one-layer soil profile's RK23 step vs homogeneous ground", pr["over_homogeneous"],
        f"<= {TARGETS['profile_ratio']}x", pr["over_homogeneous"] <= TARGETS["profile_ratio"],
        "x", f"{pr['ns_per_step_1thread']:.1f} ns/step against "
        f"{pr['homogeneous_ns_per_step_1thread']:.1f} ({pr['workload']})",
        sections=("profile",))
    pl = r["planar"]
    add("a planar (off-vertical) RK23 step vs a vertical one", pl["over_vertical"],
        f"<= {TARGETS['planar_ratio']:.0f}x", pl["over_vertical"] <= TARGETS["planar_ratio"],
        "x", f"{pl['ns_per_step_1thread']:.1f} ns/step against "
        f"{pl['vertical_ns_per_step_1thread']:.1f} ({pl['workload']}; on the lanes; the "
        f"scalar loop, which runs step control, layers and effects off vertical: "
        f"{pl['scalar_ns_per_step_1thread']:.1f})", sections=("planar",))
    cases = [k for k in STEP_CONTROL_CASES]
    add("tolerances met against dt = 1e-6 s (every case)", max(
        sc[k]["max_depth_error_m"] / sc[k]["depth_tol_m"] for k in cases),
        "<= 1 of the depth tolerance", all(sc[k]["meets_tolerances"] for k in cases), "",
        "; ".join(f"{k}: depth {sc[k]['max_depth_error_m']:.1e} m, peaks "
                  f"{sc[k]['max_peak_rel_error']:.2%}" for k in cases))
    return out
