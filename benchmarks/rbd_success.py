"""How often the rule-based dialog (RBD) succeeds, over every pose of each house and target,
under each perception mode (docs/design.md §4a: ``annotated`` and ``line-of-sight``).

Plays the RBD script (`gvdn.dialog.RuleDialogPolicy`) with the simulated operator from every
viewpoint × all 36 views × every default target and sorts each dialog's outcome
(`gvdn.dialog.rbd_stats`):

* ``success``: the operator settled on the robot's true room and gave commands;
* ``unresolved``: several candidate rooms were still left when the script ran out;
* ``no room fits``: the informed objects left no candidate room;
* ``wrong room``: the operator settled on another room, so its commands mislead;
* ``right room, no commands``: the pose is a target pose or cannot reach the target.

Usage::

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/rbd_success.py
    .venv/bin/python benchmarks/rbd_success.py --house house-II --perception annotated --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from gvdn.dialog.rbd_stats import rbd_outcomes
from gvdn.world import load_house
from gvdn.world.perception import MODES, make_perception


def print_table(row: dict[str, Any]) -> None:
    """One house × perception's figures, readable."""
    print(
        f"{row['house']}, perception {row['perception']}: {row['viewpoints']} viewpoints × 36 "
        f"views × targets {', '.join(row['targets'])} = {row['dialogs']} dialogs"
    )
    print(f"  success over all poses:   {100 * row['success_rate_all_poses']:.1f} %")
    print(f"  success over start poses: {100 * row['success_rate_start_poses']:.1f} %")
    print(
        f"  viewpoints where RBD succeeds (target × viewpoint, most views): "
        f"{100 * row['success_rate_viewpoints']:.1f} %"
    )
    print(f"  viewpoints that see nothing: {row['viewpoints_seeing_nothing']}")
    total = row["dialogs"]
    for kind, n in row["outcomes_all_poses"].items():
        print(f"    {kind:<25} {n:>5}  {100 * n / total:5.1f} %")


def main(argv: list[str] | None = None) -> int:
    """Measure and print (or ``--json``) the RBD success rates."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--house", action="append", help="house name (default: both real houses)")
    parser.add_argument(
        "--perception", action="append", help=f"perception mode (default: both, {', '.join(MODES)})"
    )
    parser.add_argument(
        "--data-dir", help="data directory (default: $GVDN_DATA_DIR, then the cache)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    perceptions = [make_perception(p) for p in args.perception or MODES]
    rows = []
    for name in args.house or ["house-I", "house-II"]:
        house = load_house(name, args.data_dir)
        for perception in perceptions:
            start = time.perf_counter()
            rows.append(rbd_outcomes(house, perception))
            rows[-1]["seconds"] = round(time.perf_counter() - start, 2)
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        print()
    else:
        for row in rows:
            print_table(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
