"""A grid's wall time with another training core, estimated from brief per-cell measurements.

Inputs are the ``--json`` lines of `bench_train_side_by_side.py` run alternately from the
checkout that trained a published grid (OLD) and from the new one, on the grid's cells and
seeds, over the same first frames (``--houses house-I,house-II --seeds 10 --world default``),
and the published grid itself. For each cell the ratio of the two cores' frames/s (medians
over the repetitions) scales the cell's published wall time (the group's ``wall_seconds`` in
its runs' metrics.csv): the estimate assumes that the whole run speeds up as its first frames
did. Lines of the new core with other seed counts (e.g. ``--seeds 3``, `make reproduce`'s)
give those grids' estimates from the same cells' 10-seed estimates, scaled by the two group
sizes' measured times.

    python benchmarks/grid_estimate.py docs/results/runs/line-of-sight_scene side_by_side.jsonl [--json]
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

from gvdn.provenance import with_commit


def _published(grid: Path) -> dict[tuple[str, str], tuple[int, float]]:
    """(method, house) → (seeds, the group's wall seconds) of a published grid."""
    cells: dict[tuple[str, str], list[float]] = {}
    for run in sorted(p for p in grid.iterdir() if p.is_dir() and p.name.count("__") == 2):
        method, house, _seed = run.name.split("__")
        with (run / "metrics.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
        cells.setdefault((method, house), []).append(float(rows[-1]["wall_seconds"]))
    return {cell: (len(walls), max(walls)) for cell, walls in cells.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("grid", type=Path, help="the published grid's runs (OLD's)")
    parser.add_argument("measurements", type=Path, help="bench_train_side_by_side.py --json lines")
    parser.add_argument("--old", help="OLD's commit (default: the commit of the first line)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    lines = [json.loads(x) for x in args.measurements.read_text().splitlines() if x.strip()]
    old = args.old or lines[0]["commit"]
    rates: dict[tuple[str, int, str, str], list[float]] = {}
    for line in lines:
        core = "old" if line["commit"] == old else "new"
        for c in line["cells"]:
            rates.setdefault((core, line["seeds"], c["method"], c["house"]), []).append(c["frames_per_s"])
    published = _published(args.grid)
    seeds = {n for (_, n, _, _) in rates}
    out = []
    for (method, house), (n, wall) in sorted(published.items()):
        old_rate, new_rate = rates.get(("old", n, method, house)), rates.get(("new", n, method, house))
        if not old_rate or not new_rate:
            continue
        ratio = statistics.median(new_rate) / statistics.median(old_rate)
        cell = {"method": method, "house": house, "seeds": n, "published_s": round(wall, 1),
                "old_frames_per_s": statistics.median(old_rate), "new_frames_per_s": statistics.median(new_rate),
                "ratio": round(ratio, 2), "estimated_s": round(wall / ratio, 1)}  # fmt: skip
        for other in sorted(seeds - {n}):
            rate = rates.get(("new", other, method, house))
            if rate:  # time ∝ seeds / rate over the same frames
                scale = (other / statistics.median(rate)) / (n / cell["new_frames_per_s"])
                cell[f"estimated_s_{other}_seeds"] = round(cell["estimated_s"] * scale, 1)
        out.append(cell)
    if not out:
        raise SystemExit("error: no cell measured by both cores")
    keys = [k for k in out[0] if k.startswith(("published_s", "estimated_s")) and all(k in c for c in out)]
    total = {k: round(sum(c[k] for c in out) / 3600, 2) for k in keys}  # only columns every cell has
    summary = {"old": old, "cells": out, "hours": total}
    if args.json:
        print(json.dumps(with_commit(summary), indent=1))
        return
    others = [k for k in total if k.startswith("estimated_s_")]
    print("| method | house | old frames/s | new frames/s | ratio | published wall | estimated wall |"
          + "".join(f" {k.removeprefix('estimated_s_').replace('_', ' ')} |" for k in others))
    print("|---|---|---:|---:|---:|---:|---:|" + "---:|" * len(others))
    for c in out:
        print(f"| {c['method']} | {c['house']} | {c['old_frames_per_s']:,.0f} | {c['new_frames_per_s']:,.0f} | "
              f"{c['ratio']:.2f} | {c['published_s'] / 60:.1f} min | {c['estimated_s'] / 60:.1f} min |"
              + "".join(f" {c[k] / 60:.1f} min |" for k in others))  # fmt: skip
    print(f"| **all** | | | | | **{total['published_s']:.2f} h** | **{total['estimated_s']:.2f} h** |"
          + "".join(f" **{total[k]:.2f} h** |" for k in others))


if __name__ == "__main__":
    main()
