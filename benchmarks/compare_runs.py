"""Whether two sets of runs of one cell agree: final success and AUC, Welch 95 % intervals.

Seeds are the units (`gvdn.experiments.results.stats`): each run gives its final success (mean
of its last 5 evaluations) and its AUC (mean success over training); the two sets' means are
compared by the Welch interval of their difference. *Consistent* when the interval contains 0.

    python benchmarks/compare_runs.py docs/results/runs/line-of-sight_scene runs/speed-check \\
        --method nav-dqn --house house-I [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gvdn.experiments.results.curves import area_mean, final_value
from gvdn.experiments.results.runs import load_runs
from gvdn.experiments.results.stats import Estimate, welch_interval


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="runs (e.g. the published ones)")
    parser.add_argument("b", type=Path, help="runs to compare with them")
    parser.add_argument("--method", required=True)
    parser.add_argument("--house", required=True)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    sides = []
    for path in (args.a, args.b):
        runs = [r for r in load_runs(path) if r.method == args.method and r.house == args.house]
        if not runs:
            raise SystemExit(f"error: no {args.method} run on {args.house} in {path}")
        sides.append(sorted(runs, key=lambda r: r.seed))
    out = {"a": str(args.a), "b": str(args.b), "method": args.method, "house": args.house,
           "seeds": [[r.seed for r in runs] for runs in sides]}  # fmt: skip
    for name, value in (("final_success", final_value), ("auc", area_mean)):
        a, b = (Estimate(tuple(value(r) for r in runs)) for runs in sides)
        ci = welch_interval(b, a)
        out[name] = {"a": a.format(3), "b": b.format(3), "a_values": a.values, "b_values": b.values,
                     "difference": b.mean - a.mean, "welch_95": ci,
                     "consistent": ci is not None and ci[0] <= 0.0 <= ci[1]}  # fmt: skip
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{args.method} on {args.house}: {len(sides[0])} runs in {args.a}, {len(sides[1])} in {args.b}")
    for name in ("final_success", "auc"):
        r = out[name]
        ci = r["welch_95"]
        interval = f"[{ci[0]:+.4f}, {ci[1]:+.4f}]" if ci else "(no interval)"
        print(f"  {name:<14} {r['a']:>24} vs {r['b']:>24}   b − a = {r['difference']:+.4f}, "
              f"Welch 95 % {interval}: {'consistent' if r['consistent'] else 'differs'}")  # fmt: skip


if __name__ == "__main__":
    main()
