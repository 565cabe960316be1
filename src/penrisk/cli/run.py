"""``penrisk run``: a Monte Carlo campaign into one netCDF result."""

from __future__ import annotations

HELP = "run a Monte Carlo landing-risk campaign (TOML config) into a netCDF result"
DESCRIPTION = """\
Run a campaign config: sample the uncertain inputs, terrains and rocks, simulate every
impact, judge success, and write one xarray dataset (netCDF through h5netcdf) with a
row per sample.  Finished chunks land in RESULT.partial/ as they finish; kill the run at
any moment and --resume continues it; the result file appears whole at the end.

examples:
  penrisk run mml_mars_reference -o mml.nc      # a shipped campaign, by name
  penrisk run campaigns/mml_mars_reference.toml -o mml.nc
  penrisk run campaigns/mml_mars_reference.toml -o mml.nc --samples 1000000 --resume
  penrisk run campaigns/mml_mars_reference.toml -o mml.nc --dask local:4
  penrisk run campaigns/mml_mars_reference.toml --until-halfwidth 0.005
  penrisk run campaigns/mml_mars_reference.toml -o mml_fit.nc --model model.toml
  penrisk run campaigns/mml_mars_reference.toml -o h.nc --effect depth_hardening \
      --set depth_hardening.h=0.5

The model (effects beyond the baseline) comes from the config's [model] table; --effect
and --effect-file add to it, --model FILE replaces its model file (and so the fitted soils
that `calibrated = "SOIL"` soil classes sample), and --set EFFECT.PARAM=VALUE sets a value.
"""


def configure(p):
    p.add_argument("config", metavar="CAMPAIGN.toml",
                   help="campaign config file, or the name of a shipped one "
                        "(mml_mars_reference, rock_abundance_sweep, lab_drop_tests)")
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
    p.add_argument("--dask-timeout", type=float, metavar="S",
                   help="seconds to wait for the --dask scheduler to answer (default 5, or "
                        "PENRISK_DASK_TIMEOUT)")
    p.add_argument("--until-halfwidth", type=float, metavar="W",
                   help="double the samples until every success probability's 95%% interval is "
                        "at most +/- W (random and sobol samplers)")
    p.add_argument("--max-samples", type=int, metavar="N",
                   help="upper limit for --until-halfwidth (default: 100x --samples)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    from penrisk.cli.model_options import add_model_arguments
    add_model_arguments(p, what="the campaign's model (on top of its [model] table)")


def run(args) -> int:
    import dataclasses
    from pathlib import Path

    from penrisk.campaign import load_campaign, run_campaign
    from penrisk.cli import CLIError
    from penrisk.io.files import check_writable

    # Before anything is read or computed; the runner checks again (it also names -o's
    # default) and decides about an existing result (--overwrite, --resume).
    check_writable(args.output, "-o", overwrite=True)

    from penrisk.inputs import parse_set
    from penrisk.model import split_effect_values
    impact_sets, values = split_effect_values(parse_set(args.sets))
    if impact_sets:
        raise CLIError(f"--set {next(iter(impact_sets))}: run takes effect parameters only "
                       "(EFFECT.PARAM=VALUE); set impact inputs in the campaign config")
    cfg = load_campaign(args.config, effects=args.effects, effect_files=args.effect_files,
                        model_file=args.model_file, values=values)
    if args.samples is not None and args.samples < 1:
        raise CLIError(f"--samples {args.samples}: must be >= 1")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise CLIError(f"--chunk-size {args.chunk_size}: must be >= 1")
    if args.seed is not None and args.seed < 0:
        raise CLIError(f"--seed {args.seed}: must be >= 0")
    cfg = cfg.with_overrides(samples=args.samples, seed=args.seed)
    if cfg.model.effects:
        from penrisk.cli.model_options import describe_values
        values_text = describe_values(cfg.model)
        sampled = ", ".join(sorted(cfg.model_dists))
        print(f"model {cfg.model.name}" + (f": {values_text}" if values_text else "")
              + (f"; sampled: {sampled}" if sampled else "")
              + ("; soil classes may set their own" if any(
                  sc.effect_dists or any("." in p for p in sc.prior_params)
                  for sc in cfg.soils.values()) else ""))
    if args.chunk_size:
        cfg = dataclasses.replace(cfg, chunk_size=args.chunk_size)
    out = Path(args.output or f"{cfg.name}.nc")
    path = run_campaign(cfg, out, resume=args.resume, overwrite=args.overwrite, dask=args.dask,
                        progress=not args.quiet, until_halfwidth=args.until_halfwidth,
                        max_samples=args.max_samples, dask_timeout=args.dask_timeout)
    print(f"result written to {path}")
    from penrisk.campaign.query import summarize_text
    print(summarize_text(path))
    return 0
