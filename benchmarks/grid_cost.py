"""What seed groups save: a grid's cells trained as seed groups against single-seed runs.

Reads two grid directories of the same cells (method × house, same frames):

* GROUPS: trained by `gvdn reproduce --seeds N` (each cell's N seeds as one process);
* SINGLES: one seed per cell trained alone (`gvdn reproduce --seeds 0-0`), the cost of a
  single-seed run on the same machine.

From each run's metrics.csv (its final ``wall_seconds``: the training process's clock, the
same for every seed of a group) it prints, per cell, the group's wall time, the single run's,
and ``N × single / group``: how many times longer the same seeds would take one by one. The
totals are the grid's wall time both ways (summed over cells; with 2 workers the grid's
elapsed time is about half of either).

    python benchmarks/grid_cost.py runs/line-of-sight runs/single-seed [--json]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from gvdn.provenance import with_commit


def _final_wall(run: Path) -> tuple[int, float] | None:
    """(frames, wall_seconds) of a run's last metrics row, or None if it has none."""
    metrics = run / "metrics.csv"
    if not metrics.is_file():
        return None
    with metrics.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return (int(rows[-1]["frames"]), float(rows[-1]["wall_seconds"])) if rows else None


def _cells(grid: Path) -> dict[tuple[str, str], list[tuple[int, float]]]:
    cells: dict[tuple[str, str], list[tuple[int, float]]] = {}
    for run in sorted(p for p in grid.iterdir() if p.is_dir() and p.name.count("__") == 2):
        method, house, _seed = run.name.split("__")
        final = _final_wall(run)
        if final is not None and (run / "done").exists():
            cells.setdefault((method, house), []).append(final)
    return cells


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("groups", type=Path)
    parser.add_argument("singles", type=Path)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    groups, singles = _cells(args.groups), _cells(args.singles)
    rows = []
    for (method, house), runs in groups.items():
        if (method, house) not in singles:
            continue
        single_frames, single_wall = singles[(method, house)][0]
        frames = {f for f, _ in runs}
        if frames != {single_frames}:
            raise SystemExit(f"error: {method} {house}: frames differ ({sorted(frames)} vs {single_frames})")
        group_wall = max(w for _, w in runs)
        rows.append({"method": method, "house": house, "seeds": len(runs), "frames": single_frames,
                     "group_s": round(group_wall, 1), "single_s": round(single_wall, 1),
                     "ratio": round(len(runs) * single_wall / group_wall, 2)})  # fmt: skip
    if not rows:
        raise SystemExit("error: no complete cell in both grids")
    total_group = sum(r["group_s"] for r in rows)
    total_single = sum(r["seeds"] * r["single_s"] for r in rows)
    summary = {"cells": rows, "group_hours": round(total_group / 3600, 2),
               "singles_hours": round(total_single / 3600, 2),
               "ratio": round(total_single / total_group, 2)}  # fmt: skip
    if args.json:
        print(json.dumps(with_commit(summary), indent=1))
        return
    print("| method | house | seeds | group wall | one seed alone | seeds × alone / group |")
    print("|---|---|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['method']} | {r['house']} | {r['seeds']} | {r['group_s'] / 60:.1f} min | "
              f"{r['single_s'] / 60:.1f} min | {r['ratio']:.2f} |")  # fmt: skip
    print(f"| **all** | | | **{summary['group_hours']:.2f} h** | "
          f"(× seeds: **{summary['singles_hours']:.2f} h**) | **{summary['ratio']:.2f}** |")


if __name__ == "__main__":
    main()
