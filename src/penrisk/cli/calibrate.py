"""``penrisk calibrate``: fit Cd and Cms per soil (and effect parameters) to a campaign."""

from __future__ import annotations

HELP = "fit Cd, Cms per soil and effect parameters to a drop-test campaign"
DESCRIPTION = """\
Fit the model to everything a drop-test campaign measured (depths, peak g, crush, and the
time series where present) by weighted least squares: Cd and Cms of every soil tested,
plus the parameters of every effect switched on (--effect NAME, --effect-file FILE.py).
Each measurement is weighted by its uncertainty: the <name>_sigma column where given,
else depth 0.01 m, peak g 10 % of the value, crush 2 mm; a trace by the noise estimated
from the trace itself, each trace counting as 5 summary values.  Weak documented priors
(log Cd, log Cms within a factor 3 of the start; effect parameters within their range)
keep the fit regular where the data cannot tell parameters apart, and the report says so.

Reported: fitted values with standard errors (from the Jacobian), identifiability, the
residual of every test, the RMSE per measured quantity before and after, the score (the
weighted RMS of residual/sigma: 1 = fit at the noise level) and its cross-validated value
(--cv loo: leave one test out; --cv K: K folds; --cv none).

--export-soils writes the fitted coefficients as a soils.csv for `penrisk compare`;
--export-prior writes a soil class for a Monte Carlo campaign ([soils.NAME] prior =
"FILE.toml"): the fitted (log Cd, log Cms) and their covariance, so that a sample is never
negative and what the drop tests leave uncertain is carried into the landing risk.

CAMPAIGN_DIR is a campaign directory or the name of a shipped campaign.

examples:
  penrisk calibrate paper-table5
  penrisk calibrate paper-table5 --effect depth_hardening --json cal.json --plot cal.png
  penrisk calibrate my-tests/ --effect-file crust.py --export-soils fitted/soils.csv
  penrisk calibrate my-tests/ --export-prior wf34.toml --prior-soil wf34
"""


def configure(p):
    p.add_argument("campaign", metavar="CAMPAIGN_DIR",
                   help="campaign directory, or the name of a shipped campaign")
    p.add_argument("--effect", dest="effects", action="append", default=[], metavar="NAME",
                   help="switch a library effect on and fit its parameters (repeatable)")
    p.add_argument("--effect-file", dest="effect_files", action="append", default=[],
                   metavar="FILE.py", help="switch on every effect a user file declares "
                   "(@penrisk.effect) and fit its parameters (repeatable)")
    add_common(p)
    p.add_argument("--export-soils", metavar="FILE.csv",
                   help="write the fitted soils as a soils.csv (for penrisk compare)")
    p.add_argument("--export-prior", metavar="FILE.toml",
                   help="write one fitted soil as a Monte Carlo soil class (TOML)")
    p.add_argument("--prior-soil", metavar="NAME",
                   help="the soil to export with --export-prior (needed when the campaign "
                        "has several)")


def add_common(p):
    p.add_argument("--json", metavar="FILE", help="write the result as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="draw the result (PNG)")
    p.add_argument("--cv", default="loo", metavar="loo|K|none",
                   help="cross-validation: leave one test out (loo, default), K folds, or none")
    p.add_argument("--dt", type=float, default=None, metavar="S",
                   help="one RK23 step for every test [s] (default: per test, "
                        "min(5e-5, half the stable step))")


def parse_cv(text):
    from penrisk.cli import CLIError
    t = str(text).strip().lower()
    if t in ("loo", "leave-one-out"):
        return "loo"
    if t in ("none", "no", "off", "0"):
        return None
    try:
        k = int(t)
    except ValueError:
        raise CLIError(f"--cv {text!r}: give loo, an integer K >= 2 or none") from None
    if k < 2:
        raise CLIError(f"--cv {text!r}: K-fold cross-validation needs K >= 2")
    return k


def load_effects(names, files):
    """Effect objects: library names (did-you-mean on a typo) and every effect of each file."""
    from penrisk.effects.registry import get_effect
    from penrisk.effects.user import load_effects_file
    effects = [get_effect(n) for n in names]
    for f in files:
        effects += load_effects_file(f)
    return effects


def run(args) -> int:
    from penrisk.calibration import calibrate, plot_calibration
    from penrisk.cli import CLIError
    from penrisk.cli.compare import resolve_campaign
    from penrisk.effects.registry import Model
    from penrisk.cli import check_outputs
    from penrisk.io.files import write_json
    from penrisk.measurements import read_campaign

    if args.dt is not None and not args.dt > 0:
        raise CLIError(f"--dt {args.dt!r}: the step must be a positive number of seconds")
    cv = parse_cv(args.cv)
    path = resolve_campaign(args.campaign)
    check_outputs(args.json, args.export_soils, args.export_prior, plot=args.plot)
    if args.prior_soil and not args.export_prior:
        raise CLIError("--prior-soil names the soil for --export-prior; give --export-prior FILE.toml")
    model = Model(load_effects(args.effects, args.effect_files))
    ds = read_campaign(path)
    if args.export_prior:
        soils = list(dict.fromkeys(str(s) for s in ds["soil"].values))
        if args.prior_soil is None and len(soils) > 1:
            raise CLIError(f"--export-prior: the campaign has {len(soils)} soils "
                           f"({', '.join(soils)}); name one with --prior-soil NAME")
        if args.prior_soil is not None and args.prior_soil not in soils:
            from penrisk._util import did_you_mean
            raise CLIError(f"--prior-soil {args.prior_soil!r} is not a soil of the campaign"
                           f"{did_you_mean(args.prior_soil, soils)}; its soils: {', '.join(soils)}")
    result = calibrate(ds, model, cv=cv, dt_s=args.dt)
    print(result.table())
    written = []
    if args.json:
        write_json(result.to_json_dict(), args.json)
        written.append(f"result written to {args.json}")
    if args.plot:
        plot_calibration(result, args.plot)
        written.append(f"plot written to {args.plot}")
    if args.export_soils:
        result.export_soils_csv(args.export_soils)
        written.append(f"fitted soils written to {args.export_soils}"
                       + (" (effect parameters are not soil columns: run compare with "
                          "--effect and these values: " + ", ".join(
                              f"{n} = {v:.6g}" for n, v in zip(
                                  result.param_names[2 * len(result.soils):], result.theta)) + ")"
                          if result.theta else ""))
    if args.export_prior:
        result.export_prior(args.export_prior, args.prior_soil)
        written.append(f"prior for soil {args.prior_soil or next(iter(result.soils))} written "
                       f"to {args.export_prior}")
    if written:
        print("\n" + "\n".join(written))
    return 0
