"""How the no-help prior's parameters were tuned (issue 15, docs/study.md "The no-help prior"):
the simulated change with assistance on ONE object (default the screwdriver) for a grid of
`span` (power) or `pinch` (precision), every other setting at the `study simulate` defaults.
The assisted trials do not depend on the prior and are run once.

    .venv/bin/python bench/study_prior_tune.py [--object screwdriver] [--grasp power]
        [--values 0.03,0.035,0.04,0.045,0.05]

Prints per value and mu the unassisted and assisted means, the change (%) with its bootstrap
interval, the share of force-closure unassisted trials, and the squared log distance from
the target change (the middle of the paper's +42% to +125% on a log scale, +79%, for power;
0% for precision), summed over mu.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

from grasp_tool.study_analysis import summarize
from grasp_tool.study_simulation import Operator, Prior, Simulation

PAPER_POWER = (42.0, 125.0)  # % (the paper's Table 6 range over its objects)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--object", default="screwdriver")
    ap.add_argument("--grasp", choices=("power", "precision"), default="power")
    ap.add_argument("--values", default=None, help="m, comma-separated (default: a grid around the default)")
    ap.add_argument("--participants", type=int, default=14)
    ap.add_argument("--trials", type=int, default=5)
    args = ap.parse_args()
    name = "span" if args.grasp == "power" else "pinch"
    default = getattr(Prior(), name)
    values = ([float(v) for v in args.values.split(",")] if args.values else
              [round(default + k * 0.005, 4) for k in range(-2, 3)])
    target = (math.sqrt((1 + PAPER_POWER[0] / 100) * (1 + PAPER_POWER[1] / 100)) if args.grasp == "power" else 1.0)
    print(f"{args.object}, {args.grasp}: target change {100 * (target - 1):+.0f}%")
    sim = Simulation([args.object], grasps=(args.grasp,), mus=(0.3, 0.5), seed=0)
    base = Operator()
    helped = sim.run(base, args.participants, args.trials, conditions=(True,))
    for v in values:
        op = replace(base, prior=replace(Prior(), **{name: v}))
        alone = sim.run(op, args.participants, args.trials, conditions=(False,))
        rows, _, _ = summarize(alone + helped, 0)
        cost, cells = 0.0, []
        for r in rows:
            held = np.mean([t.quality > 0 for t in alone if t.mu == r["mu"]])
            ratio = 1 + r["change_pct"] / 100
            cost += math.log(ratio / target) ** 2 if ratio > 0 else math.inf
            cells.append(f"mu {r['mu']:g}: U {r['mean_unassisted']:.4g} A {r['mean_assisted']:.4g} "
                         f"{r['change_pct']:+.1f}% [{r['ci_low']:+.1f}, {r['ci_high']:+.1f}] fc {held:.2f}")
        print(f"{name} {v:g} m | " + " | ".join(cells) + f" | cost {cost:.4f}")


if __name__ == "__main__":
    main()
