"""What retraining every committed result would cost: the training time behind each results tree.

A change that moves the episode draw (docs/design.md §11, "Seeds and episode draws") or any
other rule every run rests on moves every published number, so each committed tree would have
to be trained again. This reads every ``metrics.csv`` under a results folder (default
``docs/results``), groups the runs of one seed group (a run directory ``METHOD__HOUSE__SEED``
without its seed: the seeds that `gvdn reproduce` trains as one process), takes the group's
final ``wall_seconds`` (the process's clock, the same for every seed of a group) and prints
the hours per tree: the time of one worker, on the machine that trained it.

    python benchmarks/regrid_cost.py [docs/results] [--json]
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from collections import defaultdict
from pathlib import Path

from gvdn.provenance import with_commit


def _final_wall(metrics: Path) -> float:
    with metrics.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return float(rows[-1]["wall_seconds"] or 0.0) if rows else 0.0


def group_hours(results: Path) -> dict[str, dict[str, float]]:
    """Per tree (the first folder below ``results``, with ``runs/``'s condition): runs, seed
    groups and the groups' summed hours."""
    groups: dict[tuple[str, str], float] = {}
    runs: dict[str, int] = defaultdict(int)
    for metrics in sorted(results.rglob("metrics.csv")):
        parts = metrics.relative_to(results).parts
        tree = "/".join(parts[:2]) if parts[0] == "runs" else parts[0]
        group = re.sub(r"__\d+$", "", str(metrics.parent))
        groups[tree, group] = max(groups.get((tree, group), 0.0), _final_wall(metrics))
        runs[tree] += 1
    table: dict[str, dict[str, float]] = {}
    for (tree, _), seconds in groups.items():
        row = table.setdefault(tree, {"runs": runs[tree], "groups": 0, "hours": 0.0})
        row["groups"] += 1
        row["hours"] += seconds / 3600
    return dict(sorted(table.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="?", type=Path, default=Path("docs/results"))
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()
    if not args.results.is_dir():
        parser.exit(2, f"regrid_cost.py: error: {args.results} is not a folder\n")
    table = group_hours(args.results)
    total = {k: sum(row[k] for row in table.values()) for k in ("runs", "groups", "hours")}
    if args.json:
        print(json.dumps(with_commit({"trees": table, "total": total}), indent=1))
        return
    print(f"{'tree':48s} {'runs':>5s} {'groups':>6s} {'hours':>7s}")
    for tree, row in [*table.items(), ("total", total)]:
        print(f"{tree:48s} {row['runs']:5.0f} {row['groups']:6.0f} {row['hours']:7.2f}")


if __name__ == "__main__":
    main()
