"""How often the rule-based dialog (RBD) succeeds, over every pose of each house and target.

Plays the RBD script (`gvdn.dialog.RuleDialogPolicy`) with the simulated operator from every
viewpoint × all 36 views × every default target, and sorts each dialog's outcome:

* ``success``: the operator settled on the robot's true room and gave commands;
* ``unresolved``: several candidate rooms were still left when the script ran out (often the
  viewpoint sees no annotated object at all);
* ``no room fits``: the informed objects left no candidate room;
* ``wrong room``: the operator settled on another room, so its commands mislead;
* ``right room, no commands``: the pose is a target pose or cannot reach the target.

The outcome depends on the viewpoint only (Objs and the room are per viewpoint), except for
the last kind, which depends on the view. Usage::

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/rbd_success.py
    .venv/bin/python benchmarks/rbd_success.py --house house-II --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from typing import Any

from gvdn.dialog import DialogResult, RuleDialogPolicy, run_dialog, visible_categories
from gvdn.world import load_house
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import choose_targets

KINDS = ("success", "unresolved", "no room fits", "wrong room", "right room, no commands")


def outcome(result: DialogResult) -> str:
    """Which of `KINDS` a dialog ended as."""
    if result.success:
        return "success"
    if result.believed_room is None:
        return "no room fits" if not result.candidate_rooms else "unresolved"
    if result.believed_room != result.true_room:
        return "wrong room"
    return "right room, no commands"


def measure(house: House) -> dict[str, Any]:
    """RBD outcomes over all poses × targets, and per viewpoint (a viewpoint counts as a
    success when the dialog succeeds from most of its views)."""
    policy = RuleDialogPolicy()
    targets = choose_targets(house)
    kinds: Counter[str] = Counter()
    start_kinds: Counter[str] = Counter()
    per_viewpoint: Counter[str] = Counter()
    for t in targets:
        starts = set(t.start_poses.tolist())
        for v in range(house.n_viewpoints):
            wins = 0
            for view in range(N_VIEWS):
                pose = v * N_VIEWS + view
                kind = outcome(run_dialog(house, t, pose, policy))
                kinds[kind] += 1
                wins += kind == "success"
                if pose in starts:
                    start_kinds[kind] += 1
            per_viewpoint["success" if wins > N_VIEWS // 2 else "failure"] += 1
    return {
        "house": house.name,
        "targets": [t.category for t in targets],
        "viewpoints": house.n_viewpoints,
        "viewpoints_seeing_nothing": sum(
            not visible_categories(house, v) for v in range(house.n_viewpoints)
        ),
        "dialogs": sum(kinds.values()),
        "success_rate_all_poses": kinds["success"] / sum(kinds.values()),
        "success_rate_start_poses": start_kinds["success"] / max(1, sum(start_kinds.values())),
        "success_rate_viewpoints": per_viewpoint["success"] / sum(per_viewpoint.values()),
        "outcomes_all_poses": {k: kinds[k] for k in KINDS},
        "outcomes_start_poses": {k: start_kinds[k] for k in KINDS},
    }


def print_table(row: dict[str, Any]) -> None:
    """One house's figures, readable."""
    print(
        f"{row['house']}: {row['viewpoints']} viewpoints × 36 views × targets "
        f"{', '.join(row['targets'])} = {row['dialogs']} dialogs"
    )
    print(f"  success over all poses:   {100 * row['success_rate_all_poses']:.1f} %")
    print(f"  success over start poses: {100 * row['success_rate_start_poses']:.1f} %")
    print(
        f"  viewpoints where RBD succeeds (target × viewpoint, most views): "
        f"{100 * row['success_rate_viewpoints']:.1f} %"
    )
    print(f"  viewpoints that see no annotated object: {row['viewpoints_seeing_nothing']}")
    total = row["dialogs"]
    for kind, n in row["outcomes_all_poses"].items():
        print(f"    {kind:<25} {n:>5}  {100 * n / total:5.1f} %")


def main(argv: list[str] | None = None) -> int:
    """Measure and print (or ``--json``) the RBD success rates."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--house", action="append", help="house name (default: both real houses)")
    parser.add_argument(
        "--data-dir", help="data directory (default: $GVDN_DATA_DIR, then the cache)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    rows = []
    for name in args.house or ["house-I", "house-II"]:
        start = time.perf_counter()
        rows.append(measure(load_house(name, args.data_dir)))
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
