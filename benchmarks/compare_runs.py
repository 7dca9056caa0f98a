"""Whether two sets of runs of the same cells agree: final success and AUC, seed against seed.

Seeds are the units (`gvdn.reporting.stats`): each run gives its final success (mean
of its last 5 evaluations) and its AUC (mean success over training).

* Several seeds on both sides: the two means are compared by the Welch 95 % interval of their
  difference; *consistent* when it contains 0.
* One seed on the ``b`` side (a retrain of seed 0, say): *consistent* when its value lies in
  the 95 % prediction interval of one more seed of ``a`` (about 1 cell in 20 falls outside by
  chance).

Without ``--method``/``--house`` every cell of ``b`` that ``a`` also has is compared.

    python benchmarks/compare_runs.py docs/results/runs/line-of-sight_scene runs/speed-check \\
        --method nav-dqn --house house-I [--json]
    python benchmarks/compare_runs.py docs/results/runs/annotated_semantic \\
        docs/results/policies/runs/annotated_semantic
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from gvdn.provenance import source_commit
from gvdn.reporting.curves import area_mean, final_value
from gvdn.reporting.runs import load_runs
from gvdn.reporting.stats import Estimate, prediction_interval, welch_interval

QUANTITIES = (("final_success", final_value), ("auc", area_mean))


def _cells(path: Path, method: str | None, house: str | None) -> dict[tuple[str, str], list[Any]]:
    cells: dict[tuple[str, str], list[Any]] = defaultdict(list)
    for run in load_runs(path):
        if method in (None, run.method) and house in (None, run.house):
            cells[(run.method, run.house)].append(run)
    return {k: sorted(v, key=lambda r: r.seed) for k, v in cells.items()}


def compare_cell(a_runs: list[Any], b_runs: list[Any]) -> dict[str, Any]:
    """Both quantities of one cell: the two sides' estimates, the interval used, consistency."""
    out: dict[str, Any] = {"seeds": [[r.seed for r in a_runs], [r.seed for r in b_runs]]}
    for name, value in QUANTITIES:
        a, b = (Estimate(tuple(value(r) for r in runs)) for runs in (a_runs, b_runs))
        if b.n == 1:
            ci, test, inside = prediction_interval(a), "prediction", b.mean
        else:
            ci, test, inside = welch_interval(b, a), "welch", 0.0
        out[name] = {"a": a.format(3), "b": b.format(3), "a_values": a.values, "b_values": b.values,
                     "difference": b.mean - a.mean, "test": test, "interval_95": ci,
                     "consistent": ci is not None and ci[0] <= inside <= ci[1]}  # fmt: skip
    return out


def _line(name: str, r: dict[str, Any]) -> str:
    ci = r["interval_95"]
    what = "one more seed of a in" if r["test"] == "prediction" else "b − a, Welch 95 %"
    interval = f"[{ci[0]:.4f}, {ci[1]:.4f}]" if ci and r["test"] == "prediction" else (
        f"[{ci[0]:+.4f}, {ci[1]:+.4f}]" if ci else "(no interval)")  # fmt: skip
    return (f"  {name:<14} {r['a']:>24} vs {r['b']:>24}   b − a = {r['difference']:+.4f}; "
            f"{what} {interval}: {'consistent' if r['consistent'] else 'differs'}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="runs (e.g. the published ones)")
    parser.add_argument("b", type=Path, help="runs to compare with them")
    parser.add_argument("--method", help="one method (default: every method of b)")
    parser.add_argument("--house", help="one house (default: every house of b)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    a_cells, b_cells = (_cells(p, args.method, args.house) for p in (args.a, args.b))
    keys = sorted(k for k in b_cells if k in a_cells)
    if not keys:
        raise SystemExit(f"error: no cell of {args.b} is in {args.a}")
    cells = [{"method": m, "house": h, **compare_cell(a_cells[(m, h)], b_cells[(m, h)])}
             for m, h in keys]  # fmt: skip
    if args.json:
        print(json.dumps({"a": str(args.a), "b": str(args.b), "commit": source_commit(), "cells": cells}, indent=1))
        return
    for cell in cells:
        a_n, b_n = (len(s) for s in cell["seeds"])
        print(f"{cell['method']} on {cell['house']}: {a_n} runs in {args.a}, {b_n} in {args.b}")
        for name, _ in QUANTITIES:
            print(_line(name, cell[name]))
    n = sum(cell[name]["consistent"] for cell in cells for name, _ in QUANTITIES)
    print(f"consistent: {n} of {len(cells) * len(QUANTITIES)} comparisons")


if __name__ == "__main__":
    main()
