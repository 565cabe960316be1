"""``penrisk diagnose``: what is the model missing?"""

from __future__ import annotations

HELP = "find what the model misses: residual trends, effects ranked by cross-validation"
DESCRIPTION = """\
Calibrate a base model (the baseline, or the model named by --effect, --effect-file,
--model and --set) to a drop-test set and show where it fails: the trends of its
residuals with impact velocity, depth, soil, mass, limiter and stones, and over time
within the traces.  Then try every effect of the library that is not already on (and
every effect of --candidate-file) on top of it, each recalibrated with the soil
coefficients, and rank them by their cross-validated score, not by training error.
With --forward, the best significant candidate is added and the new model diagnosed
again, until nothing more is significant; the JSON's "path" lists each step.  A candidate is significant when it lowers
the baseline's cross-validated score by at least 10 % and by more than twice the standard
error of the paired per-test difference.  The force the baseline misses is fitted, with a
sparse regression, against monomials in depth z and velocity v up to third order (1, z,
v, z^2, z v, v^2, z^3, z^2 v, z v^2, v^3): from the accelerometer traces where there are
any, else from the summary values; so an effect that is not in the library still shows
its shape.  Ends with a plain verdict.

DROP_TESTS is a drop-test set directory or the name of a shipped drop-test set.

examples:
  penrisk diagnose paper-table5 --cv 5
  penrisk diagnose my-tests/ --candidate-file crust.py --json diag.json --plot diag.png
  penrisk diagnose my-tests/ --effect nose_ogive     # what is missing beyond nose_ogive
  penrisk diagnose my-tests/ --forward --json path.json
"""


def configure(p):
    from penrisk.cli.calibrate import add_common
    p.add_argument("campaign", metavar="DROP_TESTS",
                   help="drop-test set directory, or the name of a shipped drop-test set")
    from penrisk.cli.model_options import add_model_arguments
    add_model_arguments(p, what="the base model (what is still missing from it is diagnosed)")
    p.add_argument("--candidate-file", dest="candidate_files", action="append", default=[],
                   metavar="FILE.py", help="add every effect a user file declares "
                   "(@penrisk.effect) to the candidates (repeatable)")
    p.add_argument("--library", default="all", metavar="all|none|NAME,NAME",
                   help="which library effects to try (default all)")
    p.add_argument("--forward", action="store_true",
                   help="forward selection: add the best significant candidate, diagnose "
                        "again from the new model, and stop when nothing more is significant")
    add_common(p)
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args) -> int:
    import sys

    from penrisk.calibration import diagnose, plot_diagnosis
    from penrisk.cli import CLIError
    from penrisk.cli import check_outputs
    from penrisk.cli.calibrate import parse_cv, step_options
    from penrisk.cli.model_options import model_from_args
    from penrisk.effects.user import load_effects_file
    from penrisk.cli.compare import resolve_drop_tests
    from penrisk.io.files import write_json
    from penrisk.measurements import read_drop_tests

    steps = step_options(args)
    cv = parse_cv(args.cv)
    if cv is None:
        raise CLIError("--cv none: diagnose ranks candidates by their cross-validated score; "
                       "give loo or K")
    path = resolve_drop_tests(args.campaign)
    check_outputs(json=args.json, plot=args.plot)
    base, base_file = model_from_args(args)
    extra = [e for f in args.candidate_files for e in load_effects_file(f)]
    lib = args.library.strip()
    if lib.lower() == "all":
        library = True
    elif lib.lower() == "none":
        library = False
    else:
        from penrisk.effects.registry import get_effect
        library = [n.strip() for n in lib.split(",") if n.strip()]
        for n in library:
            get_effect(n)  # an unknown name: EffectError with did-you-mean
    if library is False and not extra:
        raise CLIError("--library none and no --candidate-file: there is no candidate to try")
    ds = read_drop_tests(path)
    progress = None if args.quiet else (lambda s: print(f"  {s}", file=sys.stderr, flush=True))
    start = {}
    if base_file is not None:
        for soil, coeffs in base_file.soils.items():
            start.update({f"{soil}.Cd": coeffs["Cd"], f"{soil}.Cms": coeffs["Cms"]})
    if args.forward and args.plot:
        from pathlib import Path
        check_outputs(plot=str(Path(args.plot).with_name(Path(args.plot).stem + "_final.png")))
    result = diagnose(ds, extra_effects=extra, cv=cv, library=library, progress=progress,
                      base=base, forward=args.forward, start=start, **steps)
    print(result.table())
    if args.json:
        write_json(result.to_json_dict(), args.json)
        print(f"\nresult written to {args.json}")
    if args.plot:
        if args.forward:
            from pathlib import Path

            from penrisk.plotting.loop import plot_loop
            plot_loop(result, path=args.plot)
            final = Path(args.plot).with_name(Path(args.plot).stem + "_final.png")
            plot_diagnosis(result.final, final)
            print(f"{'' if args.json else chr(10)}plot of the path written to {args.plot}, "
                  f"diagnosis of the selected model to {final}")
        else:
            plot_diagnosis(result, args.plot)
            print(f"{'' if args.json else chr(10)}plot written to {args.plot}")
    return 0
