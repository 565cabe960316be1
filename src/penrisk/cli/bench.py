"""``penrisk bench``: the kernel against plain C, solve_ivp and NumPy, on this machine."""

from __future__ import annotations

HELP = "measure the kernel against plain C, solve_ivp and NumPy on this machine"
DESCRIPTION = """\
Measure, in one run on this machine and the same baseline model (docs/model/baseline.md):
the kernel per RK23 step and per impact on one thread and on all threads, a plain C loop
of the same model (cc -O3 -march=native, skipped where there is no compiler),
scipy's solve_ivp(method="RK23") at the tolerance that gives the kernel's depth accuracy,
and a plain NumPy RK23 vectorised over the impacts; the depth accuracy each reached
against a fine-step (1e-6 s) reference, the parallel efficiency, peak memory, the cost of
a switched-on effect, the warm CLI start, and what choosing dt per impact saves.

Workload: the lab preset (test penetrator, WF 34) at v0 3-10 m/s and the Micro Mars
Lander preset at 40-60 m/s, dt = 1e-5 s.  Every target is printed with PASS or SHORT.

examples:
  penrisk bench --quick
  penrisk bench --json bench.json
"""


def configure(p):
    p.add_argument("--json", metavar="FILE", help="write every figure as JSON (atomically)")
    p.add_argument("--quick", action="store_true",
                   help="fewer impacts (still enough that call overhead does not show), the "
                        "same accuracy and targets; the 10^6-impact memory is extrapolated "
                        "from 10^5")


def run(args) -> int:
    import sys

    from penrisk.bench.run import run_bench
    from penrisk.cli import check_outputs
    from penrisk.io.files import write_json

    check_outputs(json=args.json)

    def progress(line):
        print(line, file=sys.stderr, flush=True)

    result = run_bench(quick=args.quick, progress=progress)
    print(format_report(result))
    if args.json:
        write_json(result, args.json)
        print(f"\nfigures written to {args.json}")
    return 0


def _fmt(v, unit=""):
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return str(v)
    if unit == "x":
        return f"{v:.3g}x" if v < 1000 else f"{v:,.0f}x"
    if unit == "MiB":
        return f"{v:.0f} MiB"
    if unit == "s":
        return f"{v:.2f} s"
    if unit == "ns/step":
        return f"{v:+.1f} ns/step"
    if isinstance(v, float) and abs(v) < 1.5 and unit == "":
        return f"{v:.0%}"
    return f"{v:.4g}{(' ' + unit) if unit else ''}"


def format_report(r: dict) -> str:
    """The printed report: machine, figures, accuracies, ratios and the target table."""
    m = r["machine"]
    k1, kn = r["kernel"]["one_thread"], r["kernel"]["all_threads"]
    c = r["c"]
    lines = []
    lines.append(f"penrisk bench{' --quick' if r['quick'] else ''}: {m['cpu']}, "
                 f"{m['logical_cpus']} logical CPUs, {m['memory_gib']} GiB, {m['os']}")
    lines.append(f"  python {m['python']}, numpy {m['numpy']}, numba {m['numba']} "
                 f"({m['numba_threading_layer']}), scipy {m['scipy']}, "
                 f"cc: {m['c_compiler'] or 'none'}")
    lb, ld = m.get("other_load_before"), m.get("other_load_during") or {}
    if lb is not None:
        lines.append(f"  other processes' share of the CPUs: {lb:.0%} before the run; during "
                     + ", ".join(f"{k} {v:.0%}" for k, v in ld.items() if v is not None)
                     + ("\n  ** TIMINGS DISTURBED by other processes: rerun on a quiet "
                        "machine **" if m.get("disturbed") else ""))
    w = r["workload"]
    lines.append(f"  workload: {w['lab']}; {w['mml']}; dt {w['dt_s']:g} s; "
                 f"{w['n_kernel']} impacts (kernel, C), {w['n_numpy']} (NumPy), "
                 f"{w['n_accuracy_per_preset']} per preset (accuracy, solve_ivp)")
    lines.append("")
    lines.append(f"{'method':34s} {'ns/step':>9s} {'us/impact':>11s} {'vs kernel 1T':>13s} "
                 f"{'depth error [m]':>16s}")
    err = r["depth_error_m"]
    k_us = k1["us_per_impact"]
    rows = [
        ("kernel, 1 thread", k1["ns_per_step"], k_us, 1.0, err["kernel"]),
        (f"kernel, {r['threads']} threads", kn["ns_per_step"], kn["us_per_impact"],
         kn["us_per_impact"] / k_us, err["kernel"]),
        ("plain C -O3 -march=native, 1 thread", c.get("ns_per_step"), c.get("us_per_impact"),
         (c["us_per_impact"] / k_us) if c["available"] else None, err.get("c")),
        ("NumPy RK23 vectorised, 1 thread", r["numpy"]["ns_per_impact_step"],
         r["numpy"]["us_per_impact"], r["numpy"]["us_per_impact"] / k_us, err["numpy"]),
        ("solve_ivp RK23, 1 impact at a time", None, r["scipy"]["us_per_impact"],
         r["scipy"]["us_per_impact"] / k_us, err["scipy"]),
    ]
    for name, ns, us, rel, e in rows:
        lines.append(f"{name:34s} {('%9.1f' % ns) if ns is not None else '      n/a'} "
                     f"{('%11.1f' % us) if us is not None else '        n/a'} "
                     f"{('%12.3gx' % rel) if rel is not None else '          n/a'} "
                     f"{('%16.2e' % e) if e is not None else '             n/a'}")
    if not c["available"]:
        lines.append(f"  plain C skipped: {c['reason']}")
    lines.append(f"  kernel per preset (1 thread): lab {k1['lab_us_per_impact']:.0f} us "
                 f"({k1['lab_steps_per_impact']:.0f} steps), mml {k1['mml_us_per_impact']:.0f} us "
                 f"({k1['mml_steps_per_impact']:.0f} steps); run_serial "
                 f"{k1['run_serial_ns_per_step']:.1f} ns/step; {k1['lanes']} impacts per "
                 f"thread advanced together")
    acc = r["accuracy"]["per_preset"]
    lines.append("  depth error per preset vs " + r["accuracy"]["reference"] + ": " + "; ".join(
        f"{meth} " + ", ".join(f"{p} {v:.1e}" for p, v in d.items())
        for meth, d in acc.items() if d))
    s = r["scipy"]["per_preset"]
    lines.append("  solve_ivp tolerance kept: " + "; ".join(
        f"{p} rtol {v['rtol']:.0e} atol {v['atol']:.0e} ({v['us_per_impact'] / 1e3:.1f} ms/impact"
        f", {v['search'][-1]['rhs_evals_per_impact']:.0f} RHS calls)" for p, v in s.items()))
    e = r["effects"]
    lines.append(f"  effect {e['model']}: {e['ns_per_step_1thread']:.1f} ns/step vs baseline "
                 f"{e['baseline_ns_per_step_1thread']:.1f} ({e['extra_ns_per_step']:+.1f} ns)"
                 + (f"; the same in C {e['c_ns_per_step']:.1f} vs {e['c_baseline_ns_per_step']:.1f}"
                    f" ({e['c_extra_ns_per_step']:+.1f} ns)" if "c_ns_per_step" in e else ""))
    sc = r["step_control"]
    for case in ("mml_default", "mml_campaign", "lab"):
        d = sc[case]
        lines.append(f"  step control {case} (depth {d['depth_tol_m']:g} m, peaks "
                     f"{d['peak_rel_tol']:.0%}): {d['steps_per_impact']:.0f} steps "
                     f"(+{d['rejected_per_impact']:.0f} retried) vs {d['steps_per_impact_fixed']:.0f} "
                     f"at 1e-5 s; {d['controlled_us_per_impact']:.1f} vs "
                     f"{d['fixed_us_per_impact']:.1f} us/impact on 1 thread (x{d['speedup']:.1f}), "
                     f"{d['ns_per_step_tried']:.1f} ns per step tried; errors vs dt 1e-6 s: depth "
                     f"{d['max_depth_error_m']:.1e} m, peaks {d['max_peak_rel_error']:.2%}")
    camp = sc["campaign"]
    line = f"  campaign {camp['config']} at 10^6 samples: {camp['campaign_1e6_s']:.1f} s end to end"
    if camp["extrapolated"]:
        line += " (extrapolated from " + ", ".join(
            f"{n}: {t:.1f} s" for n, t in camp["measured_s"].items()) + ")"
    if any(len(ts) > 1 for ts in camp["rounds_s"].values()):
        line += "; each size the faster of " + ", ".join(
            f"{n}: {' and '.join(f'{t:.1f}' for t in ts)} s" for n, ts in camp["rounds_s"].items())
    if "cores_busy" in camp:
        line += "; cores busy (CPU over wall time) " + ", ".join(
            f"{n}: {c:.2f}" for n, c in camp["cores_busy"].items())
    lines.append(line)
    mem = r["memory"]
    lines.append(f"  memory: {mem['bytes_per_impact']:.0f} B per impact, "
                 f"{mem['bytes_for_1e6'] / 2**20:.0f} MiB for 10^6 impacts"
                 f"{' (extrapolated from %d)' % mem['n_measured'] if mem['extrapolated_to_1e6'] else ''}"
                 f", {mem['impacts_per_s_all_threads']:,.0f} MML impacts/s; NumPy peak "
                 f"{r['numpy']['tracemalloc_peak_bytes'] / 2**20:.1f} MiB for "
                 f"{r['numpy']['n_impacts']} impacts; this process maxrss "
                 f"{(r['peak_memory']['process_maxrss_kib'] or 0) / 1024:.0f} MiB")
    cli = r["cli"]
    lines.append(f"  CLI: `{cli['command']}` {cli['warm_s']:.2f} s warm (first "
                 f"{cli['first_s']:.2f} s); imports + parser + kernel load "
                 f"{_fmt(cli.get('to_first_impact_s'), 's')}")
    lines.append("")
    lines.append(f"{'target':62s} {'figure':>12s}  {'wanted':28s} result")
    for t in r["targets"]:
        status = "n/a" if t["met"] is None else ("PASS" if t["met"] else "SHORT")
        if t.get("disturbed"):
            status += " (disturbed)"
        lines.append(f"{t['name']:62s} {_fmt(t['value'], t['unit']):>12s}  "
                     f"{t['target']:28s} {status}")
        if t["note"]:
            lines.append(f"    {t['note']}")
    lines.append(f"\n({r['wall_s']:.0f} s)")
    return "\n".join(lines)
