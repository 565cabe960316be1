"""``penrisk run``: a Monte Carlo campaign into one netCDF result."""

from __future__ import annotations

HELP = "run a Monte Carlo landing-risk campaign (TOML config) into a netCDF result"
DESCRIPTION = """\
Run a campaign config: sample the uncertain inputs, terrains and rocks, simulate every
impact, judge success, and write one xarray dataset (netCDF through h5netcdf) with a
row per sample.  Finished chunks land in RESULT.partial/ as they finish; kill the run at
any moment and --resume continues it; the result file appears whole at the end.

examples:
  penrisk run campaigns/mml_mars_reference.toml -o mml.nc
  penrisk run campaigns/mml_mars_reference.toml -o mml.nc --samples 1000000 --resume
  penrisk run campaigns/mml_mars_reference.toml -o mml.nc --dask local:4
  penrisk run campaigns/mml_mars_reference.toml --until-halfwidth 0.005
"""


def configure(p):
    p.add_argument("config", metavar="CAMPAIGN.toml", help="campaign config (see campaigns/)")
    p.add_argument("-o", "--output", metavar="RESULT.nc",
                   help="result file (default: the config's name with .nc, here)")
    p.add_argument("--samples", type=int, metavar="N",
                   help="total samples over all terrains and designs (default: the config's)")
    p.add_argument("--seed", type=int, metavar="S", help="random seed (default: the config's)")
    p.add_argument("--chunk-size", type=int, metavar="N",
                   help="samples per chunk written to disk (default: the config's)")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run (refused if config, seed or samples changed)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing result")
    p.add_argument("--dask", metavar="local:N|tcp://HOST:PORT",
                   help="run on a dask.distributed cluster: a LocalCluster of N worker processes, "
                        "or an existing scheduler")
    p.add_argument("--until-halfwidth", type=float, metavar="W",
                   help="double the samples until every success probability's 95%% interval is "
                        "at most +/- W (random and sobol samplers)")
    p.add_argument("--max-samples", type=int, metavar="N",
                   help="upper limit for --until-halfwidth (default: 100x --samples)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import dataclasses
    from pathlib import Path

    from penrisk.campaign import load_campaign, run_campaign
    from penrisk.cli import CLIError

    cfg = load_campaign(args.config)
    if args.samples is not None and args.samples < 1:
        raise CLIError(f"--samples {args.samples}: must be >= 1")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise CLIError(f"--chunk-size {args.chunk_size}: must be >= 1")
    if args.seed is not None and args.seed < 0:
        raise CLIError(f"--seed {args.seed}: must be >= 0")
    cfg = cfg.with_overrides(samples=args.samples, seed=args.seed)
    if args.chunk_size:
        cfg = dataclasses.replace(cfg, chunk_size=args.chunk_size)
    out = Path(args.output or f"{cfg.name}.nc")
    path = run_campaign(cfg, out, resume=args.resume, overwrite=args.overwrite, dask=args.dask,
                        progress=not args.quiet, until_halfwidth=args.until_halfwidth,
                        max_samples=args.max_samples)
    print(f"result written to {path}")
    from penrisk.campaign.query import summarize_text
    print(summarize_text(path))
    return 0
