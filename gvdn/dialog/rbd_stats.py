"""How the rule-based dialog (RBD) fares from every pose of a house, under a perception.

Plays the RBD script (`RuleDialogPolicy`) with the simulated operator from every viewpoint ×
all 36 views × every default target and sorts each dialog's outcome:

* ``success``: the operator settled on the robot's true room and gave commands;
* ``unresolved``: several candidate rooms were still left when the script ran out (often the
  viewpoint sees nothing that singles out a room);
* ``no room fits``: the informed objects left no candidate room;
* ``wrong room``: the operator settled on another room, so its commands mislead (an object
  seen through a door named first);
* ``right room, no commands``: the pose is a target pose or cannot reach the target.

`gvdn perception`, `gvdn houses --json` and ``benchmarks/rbd_success.py`` print these figures.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from gvdn.dialog.ceiling import ceiling_summary
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import DialogResult, run_dialog
from gvdn.world.house import N_VIEWS, House
from gvdn.world.perception import Perception, make_perception, perception_counts, sightings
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


def rbd_outcomes(house: House, perception: str | Perception | None = None) -> dict[str, Any]:
    """RBD outcomes over all poses × default targets, over the start poses only, and per
    viewpoint (a target × viewpoint counts as a success when most of its views succeed)."""
    perception = make_perception(perception)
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
                kind = outcome(run_dialog(house, t, pose, policy, perception=perception))
                kinds[kind] += 1
                wins += kind == "success"
                if pose in starts:
                    start_kinds[kind] += 1
            per_viewpoint["success" if wins > N_VIEWS // 2 else "failure"] += 1
    total = sum(kinds.values())
    seen = sightings(house, perception)
    return {
        "house": house.name,
        "perception": perception.name,
        "targets": [t.category for t in targets],
        "viewpoints": house.n_viewpoints,
        "viewpoints_seeing_nothing": sum(not c for c in seen.visible_categories),
        "dialogs": total,
        "success_rate_all_poses": kinds["success"] / total,
        "wrong_room_rate_all_poses": kinds["wrong room"] / total,
        "success_rate_start_poses": start_kinds["success"] / max(1, sum(start_kinds.values())),
        "success_rate_viewpoints": per_viewpoint["success"] / sum(per_viewpoint.values()),
        "outcomes_all_poses": {k: kinds[k] for k in KINDS},
        "outcomes_start_poses": {k: start_kinds[k] for k in KINDS},
    }


def perception_summary(house: House, perception: str | Perception | None = None) -> dict[str, Any]:
    """The counts of `gvdn perception`'s table for one mode: what is seen
    (`perception_counts`), how the rule-based script does with it, and the dialog probe of
    every viewpoint: the script against the best dialog possible (``"ceiling"``,
    `gvdn.dialog.ceiling.ceiling_summary`)."""
    rbd = rbd_outcomes(house, perception)
    targets = choose_targets(house)
    probe = ceiling_summary(house, targets[0], perception) if targets else None
    return {
        **perception_counts(house, perception),
        "rbd_success_rate": round(rbd["success_rate_all_poses"], 4),
        "rbd_wrong_room_rate": round(rbd["wrong_room_rate_all_poses"], 4),
        "ceiling": probe,
    }
