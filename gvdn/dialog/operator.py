"""The simulated remote operator (paper A.2, SPEC §5): knows the map, not the robot's pose.

It keeps a list of candidate rooms, starting with every Matterport region. Each
``inform(object=c)`` deletes the rooms holding no object of category ``c`` (an object's room is
the room of the viewpoint from which it appears largest, so an object seen through a door can
point at the wrong room). When exactly one room is left it plans the shortest action path to
the target — from the robot's true pose if that is the robot's room, otherwise from the
believed room's representative pose, so the commands mislead — informs the first ≤ 3 actions
and the dialog is over. Every rule is listed in ``docs/dialog.md``; in short:

* ``inform(object=c)``: keep the candidate rooms holding a ``c``; one left → commands (end);
  several left → ``request(object)``; none left → ``not_clear`` (for good: candidates only
  shrink, so every later inform is answered ``not_clear`` too);
* ``greeting`` → ``greeting`` + ``request(object)``; ``thanks`` → ``welcome``;
  ``closing`` → ``closing`` (end); ``not_clear`` → its last act again; ``you_just_said`` →
  ``you_just_said`` carrying its last act's slots; ``request_next_act`` and ``ok`` →
  ``request(object)``, or ``not_clear`` when no room is left (a house with one room: commands).

Commands follow one shortest path: at each pose the lowest-numbered locomotive action
(left, right, up, down, forward) that brings the target one action closer. No path (the
target is unreachable, or the start is already a target pose) means no commands, and a
dialog without commands is a failure even when the room is right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gvdn.dialog.acts import DialogAct
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES, pose_index, transitions
from gvdn.world.paths import shortest_path
from gvdn.world.task import Target

MAX_COMMANDS = 3
MAX_TURNS = 20
REPRESENTATIVE_HEADING = 0
REPRESENTATIVE_ELEVATION = 1


@dataclass(frozen=True)
class OperatorConfig:
    """The operator's limits (paper A.2)."""

    max_commands: int = MAX_COMMANDS
    """commands informed at most ("no more than 3", A.2)"""
    max_turns: int = MAX_TURNS
    """dialog turns at most ("the max dialog turns are set 20", A.2)"""


def room_masks(house: House) -> dict[str, int]:
    """Category → bit mask of the rooms holding an object of it (cached on the house)."""
    if "room_masks" not in house.cache:
        masks: dict[str, int] = {}
        for room, categories in house.room_categories.items():
            for c in categories:
                masks[c] = masks.get(c, 0) | (1 << room)
        house.cache["room_masks"] = masks
    return house.cache["room_masks"]


def representative_pose(house: House, room: int) -> int | None:
    """The pose the operator plans from for a room: its viewpoint nearest the room's centroid
    (among viewpoints with neighbours), heading 0, level elevation; None for an empty room."""
    if ("representative", room) in house.cache:
        return house.cache[("representative", room)]
    members = [vp for vp in house.viewpoints if vp.region == room and vp.neighbors]
    pose = None
    if members:
        centroid = [sum(vp.position[i] for vp in members) / len(members) for i in range(3)]
        best = min(members, key=lambda vp: math.dist(vp.position, centroid))
        v = house.viewpoint_index[best.id]
        pose = pose_index(v, REPRESENTATIVE_HEADING, REPRESENTATIVE_ELEVATION)
    house.cache[("representative", room)] = pose
    return pose


def plan_commands(house: House, target: Target, from_pose: int | None, limit: int) -> list[str]:
    """The first ``limit`` actions of a shortest path to the target (names), [] if none."""
    if from_pose is None:
        return []
    actions = shortest_path(transitions(house), target.distance, from_pose, max_len=limit)
    return [MOVE_NAMES[a] for a in actions]


@dataclass
class Operator:
    """One dialog's operator: call `reply` with each robot act."""

    house: House
    target: Target
    robot_pose: int
    config: OperatorConfig = field(default_factory=OperatorConfig)
    candidates: int = -1
    """bit mask of the candidate rooms (all rooms at the start)"""
    believed_room: int | None = None
    commands: list[str] = field(default_factory=list)
    last_act: DialogAct | None = None
    done: bool = False

    def __post_init__(self) -> None:
        if self.candidates < 0:
            self.candidates = (1 << len(self.house.rooms)) - 1

    @property
    def true_room(self) -> int:
        """The robot's real room."""
        return self.house.viewpoints[self.robot_pose // N_VIEWS].region

    @property
    def candidate_rooms(self) -> list[int]:
        """Candidate room ids, ascending."""
        return [r for r in range(len(self.house.rooms)) if self.candidates >> r & 1]

    @property
    def success(self) -> bool:
        """The dialog succeeded: the operator found the robot's true room and gave commands."""
        return self.believed_room == self.true_room and bool(self.commands)

    def reply(self, act: DialogAct) -> DialogAct:
        """The operator's answer to one robot act (the dialog may end: see `done`)."""
        if self.done:
            raise RuntimeError("the operator has ended this dialog")
        answer = self._answer(act)
        self.last_act = answer
        return answer

    def _answer(self, act: DialogAct) -> DialogAct:
        kind = act.act
        if kind == "inform":
            return self._on_inform(str(act.inform_slots.get("object", "")))
        if kind == "greeting":
            return DialogAct("greeting", request_slots=("object",))
        if kind == "closing":
            self.done = True
            return DialogAct("closing")
        if kind == "thanks":
            return DialogAct("welcome")
        if kind in ("not_clear", "you_just_said"):
            return self._repeat(kind)
        if kind == "request_next_act" and (room := self._single_room()) is not None:
            return self._give_commands(room)  # only a one-room house gets here
        return self._ask_for_more()  # request_next_act with several or no rooms left, ok

    def _single_room(self) -> int | None:
        """The one candidate room, or None when several or none are left."""
        c = self.candidates
        return c.bit_length() - 1 if c and c & (c - 1) == 0 else None

    def _on_inform(self, category: str) -> DialogAct:
        self.candidates &= room_masks(self.house).get(category, 0)
        room = self._single_room()
        return self._ask_for_more() if room is None else self._give_commands(room)

    def _ask_for_more(self) -> DialogAct:
        if self.candidates == 0:
            return DialogAct("not_clear")
        return DialogAct("request", request_slots=("object",))

    def _repeat(self, kind: str) -> DialogAct:
        last = self.last_act or DialogAct("request", request_slots=("object",))
        if kind == "you_just_said":
            return DialogAct("you_just_said", last.inform_slots, last.request_slots)
        return last

    def _give_commands(self, room: int) -> DialogAct:
        self.believed_room = room
        start = self.robot_pose if room == self.true_room else representative_pose(self.house, room)
        self.commands = plan_commands(self.house, self.target, start, self.config.max_commands)
        self.done = True
        label = self.house.rooms[room].name
        return DialogAct("inform", {"room": label, "commands": tuple(self.commands)})
