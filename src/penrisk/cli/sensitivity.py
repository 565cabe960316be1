"""``penrisk sensitivity``: Sobol' indices of depth, payload g and success for one terrain."""

from __future__ import annotations

HELP = "rank a campaign's uncertain inputs by their Sobol' indices for one terrain"
DESCRIPTION = """\
Variance-based global sensitivity of one terrain of a campaign config: first-order and
total Sobol' indices (scipy.stats.sobol_indices, Saltelli 2010) of the penetration depth,
the payload peak g and landing success, for every uncertain input of that terrain: the
global inputs (impact.v0_mps, ...), the sampled parameters of its soil classes, the soil
class choice when it mixes several (soil_class) and the rock draw when it has rocks
(rock).  The model runs n (d + 2) times for d inputs, through the campaign's own engine;
95 % intervals come from a bootstrap of those runs.  A total index near 0 means the input
can be fixed; the gap between total and first order is what it does through interactions.

examples:
  penrisk sensitivity campaigns/mml_mars_reference.toml
  penrisk sensitivity campaigns/mml_mars_reference.toml --terrain viking_like --n 4096 \\
      --json viking.json --plot viking.png
  penrisk sensitivity campaigns/lab_drop_tests.toml --design 1
"""


def configure(p):
    p.add_argument("config", metavar="CAMPAIGN.toml", help="campaign config (see campaigns/)")
    p.add_argument("--terrain", metavar="NAME", help="terrain to analyse (default: the first)")
    p.add_argument("--design", type=int, default=0, metavar="K",
                   help="design of the [design] grid, numbered from 0 (default: 0)")
    p.add_argument("--n", type=int, default=1024, metavar="N",
                   help="base sample size, a power of 2 (default: 1024); the model runs "
                        "N (d + 2) times")
    p.add_argument("--seed", type=int, metavar="S",
                   help="seed of the Sobol' points (default: the config's)")
    p.add_argument("--resamples", type=int, default=199, metavar="B",
                   help="bootstrap resamples for the 95%% intervals (default: 199; 0: none)")
    p.add_argument("--json", metavar="FILE", help="write the indices as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="bar chart of the indices")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from penrisk.campaign.config import load_campaign
    from penrisk.campaign.sensitivity import sobol_sensitivity
    from penrisk.cli import CLIError, check_outputs
    from penrisk.io.files import write_json
    from penrisk.plotting import plot_sensitivity

    check_outputs(json=args.json, plot=args.plot)
    if args.resamples < 0:
        raise CLIError(f"--resamples {args.resamples}: must be >= 0")
    if args.seed is not None and args.seed < 0:
        raise CLIError(f"--seed {args.seed}: must be >= 0")
    cfg = load_campaign(args.config)
    result = sobol_sensitivity(cfg, args.terrain, args.n, design=args.design, seed=args.seed,
                               bootstrap=args.resamples > 0, n_resamples=max(args.resamples, 1),
                               progress=not args.quiet)
    print(result.table())
    if args.json:
        write_json(result.to_dict(), args.json)
        print(f"indices written to {args.json}")
    if args.plot:
        plot_sensitivity(result, args.plot)
        print(f"plot written to {args.plot}")
    return 0
