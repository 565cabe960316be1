"""Benchmark: ``diagnose`` on a 20-test synthetic campaign with traces, leave-one-out.

    PYTHONPATH=src python -m penrisk.calibration.bench_diagnose [--tests 20] [--cv loo]
        [--effect depth_hardening] [--theta 0.5] [--depth-tol M [--peak-tol R]]

Writes the campaign to a temporary directory (hidden ``depth_hardening`` with h = 0.5 m by
default, the default noise of :func:`~penrisk.calibration.synthetic.synthetic_campaign`,
three traces per test), runs :func:`~penrisk.calibration.diagnose` once to compile every
model variant (numba caches them on disk, so a second start skips this), then times a
second, warm run, and prints the wall time of every calibration, the kernel calls and the
kernel rows run.  Not a test: timings depend on the machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m penrisk.calibration.bench_diagnose")
    p.add_argument("--tests", type=int, default=20)
    p.add_argument("--cv", default="loo")
    p.add_argument("--effect", default="depth_hardening")
    p.add_argument("--theta", type=float, nargs="*", default=[0.5])
    p.add_argument("--depth-tol", type=float, default=None, metavar="M",
                   help="calibrate under step control to this depth accuracy [m] "
                        "(default: the fixed per-test step)")
    p.add_argument("--peak-tol", type=float, default=None, metavar="R",
                   help="with step control: the relative peak accuracy (default 0.01)")
    p.add_argument("--no-warmup", action="store_true",
                   help="time the first run (compiling the variants not yet cached)")
    args = p.parse_args(argv)
    import numba

    from penrisk.calibration import diagnose, synthetic_campaign

    cv = args.cv if args.cv == "loo" else int(args.cv)
    steps = {"depth_tol_m": args.depth_tol, "peak_rel_tol": args.peak_tol}
    effect = None if args.effect in ("", "none") else args.effect
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        camp = synthetic_campaign(f"{tmp}/bench", effect=effect,
                                  theta=args.theta if effect else None, n_tests=args.tests,
                                  seed=2)
        t_gen = time.perf_counter() - t0
        if not args.no_warmup:
            t0 = time.perf_counter()
            diagnose(camp.path, cv=2, library=True, **steps)
            t_warm = time.perf_counter() - t0
        lines = []
        t0 = time.perf_counter()
        d = diagnose(camp.path, cv=cv, progress=lines.append, **steps)
        wall = time.perf_counter() - t0
    print(f"diagnose on {args.tests} synthetic tests with traces (hidden {effect} "
          f"{args.theta if effect else ''}), cv {d.cv}, {numba.get_num_threads()} numba threads, "
          f"{d.baseline.dt_s['rule']}")
    print(f"  campaign generated in {t_gen:.1f} s"
          + ("" if args.no_warmup else f"; warm-up run (compiles, cv 2) {t_warm:.1f} s"))
    for line in lines:
        print(f"  {line}")
    res = [d.baseline] + [c.result for c in d.candidates]
    calls = sum(r.optimizer["kernel_calls"] for r in res)
    trials = sum(r.n_trials for r in res)
    rows = sum(r.evaluator.n_rows_run for r in res)
    print(f"  total {wall:.1f} s: {calls} kernel calls, {trials} parameter trials, "
          f"{rows} impact rows integrated")
    print(f"  verdict: {d.verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
