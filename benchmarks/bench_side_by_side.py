"""``gvdn bench`` of two source trees side by side, alternating, in one session.

Speed is a ratio, not a time: this runs ``python -m gvdn bench --json`` with ``PYTHONPATH``
set to each tree in turn (``--rounds`` times, alternating, so both see the same machine load)
and prints each figure's median for both and their ratio. Typical use, against the previous
commit::

    git worktree add --detach ../perception-base HEAD~1
    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/bench_side_by_side.py \\
        ../perception-base . --rounds 5 --save docs/results/bench_side_by_side.json
    git worktree remove ../perception-base
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any


def bench(tree: Path, args: list[str]) -> dict[str, float]:
    """One ``gvdn bench --json`` of the package in ``tree``, flattened to figure → steps/s."""
    env = {**os.environ, "PYTHONPATH": str(tree.resolve())}
    out = subprocess.run(
        [sys.executable, "-m", "gvdn", "bench", "--json", *args],
        env=env,
        cwd=tree,
        check=True,
        capture_output=True,
        text=True,
    )
    result = json.loads(out.stdout)
    figures = {"single env": result["single_env_steps_per_s"]}
    for b in result["batched"]:
        figures[f"batched {b['n_envs']}"] = b["steps_per_s"]
        figures[f"batched {b['n_envs']} + features"] = b["with_features_steps_per_s"]
    return figures


def main(argv: list[str] | None = None) -> int:
    """Alternate, then print medians and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "before", type=Path, help="source tree measured first (e.g. the previous commit)"
    )
    parser.add_argument("after", type=Path, help="source tree compared with it (e.g. .)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--save", type=Path, help="write every measurement and the medians as JSON")
    parser.add_argument("bench_args", nargs="*", help="extra `gvdn bench` options, after --")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    for i in range(args.rounds):
        for side in ("before", "after"):
            print(f"round {i + 1}/{args.rounds}: {side}", file=sys.stderr, flush=True)
            runs[side].append(bench(getattr(args, side), args.bench_args))
    rows: list[dict[str, Any]] = []
    for key in runs["before"][0]:
        before = statistics.median(r[key] for r in runs["before"])
        after = statistics.median(r[key] for r in runs["after"])
        pairs = [a[key] / b[key] for b, a in zip(runs["before"], runs["after"], strict=True)]
        rows.append({"figure": key, "before": before, "after": after, "ratio": after / before,
                     "median_pair_ratio": statistics.median(pairs)})  # fmt: skip
    width = max(len(r["figure"]) for r in rows)
    print(f"{'steps per second':<{width}}  {'before':>14}  {'after':>14}  ratio  (pairwise)")
    for r in rows:
        print(f"{r['figure']:<{width}}  {r['before']:>14,.0f}  {r['after']:>14,.0f}  "
              f"{r['ratio']:.3f}  ({r['median_pair_ratio']:.3f})")  # fmt: skip
    if args.save:
        document = {"before": str(args.before), "after": str(args.after), "rounds": args.rounds,
                    "medians": rows, "runs": runs}  # fmt: skip
        args.save.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
