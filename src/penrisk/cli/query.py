"""``penrisk query``: what a campaign result says about one terrain (and design), or all."""

from __future__ import annotations

HELP = "ask a campaign result: P(success) with its interval, depth bandwidth, failure modes"
DESCRIPTION = """\
Answer from a campaign result (penrisk run): for each terrain (and, where the campaign
sweeps a design grid, each design) the probability of success with its 95 % confidence
interval (Wilson or Clopper-Pearson for random sampling; from the independent randomised
replicates for scrambled Sobol), the depth bandwidth (min, 1/5/50/95/99 percentiles,
max), payload peak g and limiter crush statistics, and the failure modes: the first cause
of each failed sample (these sum with success to 1) and the marginal probability of each
condition (several can apply to one sample).  With several designs and no --design, it
also says which design gives each terrain the best chance of success.

examples:
  penrisk query mml.nc
  penrisk query mml.nc --terrain viking_like --json viking.json
  penrisk query sweep.nc --terrain rock_strewn --design 2
"""


def configure(p):
    p.add_argument("result", metavar="RESULT.nc", help="campaign result written by penrisk run")
    p.add_argument("--terrain", metavar="NAME", help="one terrain (default: every terrain)")
    p.add_argument("--design", type=int, metavar="N",
                   help="one design of the campaign's [design] grid, by index (default: all)")
    p.add_argument("--interval", choices=("wilson", "clopper-pearson"), default="wilson",
                   help="binomial interval for random and lhs sampling (default: wilson); "
                        "sobol results always use their replicates")
    p.add_argument("--json", metavar="FILE", help="also write the answer as JSON")


def run(args) -> int:
    from penrisk.campaign.query import format_query, query
    from penrisk.cli import check_outputs
    from penrisk.io.files import write_json

    check_outputs(args.json)
    answer = query(args.result, terrain=args.terrain, design=args.design, method=args.interval)
    answer["result"] = str(args.result)
    print(format_query(answer))
    if args.json:
        write_json(answer, args.json)
        print(f"\nanswer written to {args.json}")
    return 0
