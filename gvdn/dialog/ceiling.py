"""The best dialog any robot policy could have at a viewpoint: the learned dialog's ceiling.

Under the operator's rules (docs/dialog.md §2) a dialog succeeds only when the operator settles
on the robot's true room and gives commands, and an ``inform`` of a category that the
operator's map places nowhere in the robot's room removes that room for good. So the best a
policy can do is to inform only categories it sees (Objs) that the map places in its own room,
in the order that leaves one room soonest. It succeeds exactly when the rooms holding all those
categories are the robot's room alone (and commands can be planned from its pose); a
breadth-first search over the operator's candidate-room masks gives the fewest informs.

Reports put the learned dialog and the RBD script beside this ceiling, with the same probe:
one dialog from every viewpoint with neighbours (`probe_viewpoints`), at heading 0 and level
elevation, for the house's first target (the dialog state holds no target, so the target only
decides whether the operator has commands to give).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gvdn.dialog.operator import commands_table, room_masks
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import run_dialog
from gvdn.dialog.state import visible_categories
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import House
from gvdn.world.navigation import pose_index
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import Target

PROBE_HEADING = 0
PROBE_ELEVATION = 1


def probe_viewpoints(house: House) -> list[int]:
    """The viewpoints a dialog probe asks from: every viewpoint with a navigation edge."""
    return [v for v, vp in enumerate(house.viewpoints) if vp.neighbors]


def probe_pose(viewpoint: int) -> int:
    """The pose a probe asks from at a viewpoint: heading 0, level elevation."""
    return pose_index(viewpoint, PROBE_HEADING, PROBE_ELEVATION)


def best_informs(
    house: House,
    viewpoint: int,
    perception: str | Perception | None = None,
    vocabulary: Sequence[str] | None = None,
) -> list[str] | None:
    """The shortest list of categories to inform that leaves the operator the robot's room
    alone, informing only categories of the dialog vocabulary (default: the house's, objects
    rule) seen there that the map places in that room (None when no such list exists)."""
    room = house.viewpoints[viewpoint].region
    masks = room_masks(house)
    own = 1 << room
    sayable = set(dialog_vocabulary(house) if vocabulary is None else vocabulary)
    useful = [c for c in visible_categories(house, viewpoint, perception)
              if c in sayable and masks.get(c, 0) & own]  # fmt: skip
    frontier: dict[int, list[str]] = {(1 << len(house.rooms)) - 1: []}
    seen = set(frontier)
    while frontier:
        following: dict[int, list[str]] = {}
        for mask, said in frontier.items():
            for c in useful:
                left = mask & masks[c]
                if left == own:
                    return [*said, c]
                if left not in seen:
                    seen.add(left)
                    following[left] = [*said, c]
        frontier = following
    return None


@dataclass(frozen=True)
class CeilingDialog:
    """The ceiling at one viewpoint."""

    viewpoint: int
    success: bool
    informs: tuple[str, ...]
    """what to inform, in order (empty when no dialog can succeed there)"""


def ceiling_dialogs(
    house: House,
    target: Target,
    perception: str | Perception | None = None,
    vocabulary: Sequence[str] | None = None,
) -> list[CeilingDialog]:
    """The ceiling at every probe viewpoint (`probe_viewpoints`) for ``target``, informing
    only the dialog ``vocabulary`` (default: the house's, objects rule)."""
    perception = make_perception(perception)
    _, lengths = commands_table(house, target)
    out = []
    for v in probe_viewpoints(house):
        informs = best_informs(house, v, perception, vocabulary)
        success = informs is not None and bool(lengths[probe_pose(v)] > 0)
        out.append(CeilingDialog(v, success, tuple(informs or ()) if success else ()))
    return out


def ceiling_summary(
    house: House, target: Target, perception: str | Perception | None = None
) -> dict[str, Any]:
    """Counts of probe viewpoints: the ceiling's successes and the RBD script's successes and
    misled dialogs (`gvdn perception --json`'s ``"ceiling"``)."""
    perception = make_perception(perception)
    best = ceiling_dialogs(house, target, perception)
    script = [run_dialog(house, target, probe_pose(d.viewpoint), RuleDialogPolicy(), perception=perception)
              for d in best]  # fmt: skip
    return {
        "viewpoints": len(best),
        "success": sum(d.success for d in best),
        "script_success": sum(r.success for r in script),
        "script_misled": sum(r.misled for r in script),
    }
