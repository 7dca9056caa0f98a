"""The simulated remote operator (paper A.2, docs/design.md §5): knows the map, not the robot's pose.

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
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.acts import ROBOT_ACTS, DialogAct
from gvdn.dialog.vocabulary import OBJECTS, check_rule
from gvdn.errors import FieldError, check_ranges
from gvdn.world.geodesic import geodesic_m
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES, pose_index, transitions
from gvdn.world.paths import UNREACHABLE, optimal_actions
from gvdn.world.task import Target

MAX_COMMANDS = 3
MAX_TURNS = 20
MAX_COMMANDS_BOUND = 100
"""a bound on ``max_commands`` (the paper: 3), checked before per-turn arrays are allocated"""
MAX_TURNS_BOUND = 1000
"""a bound on ``max_turns`` (the paper: 20)"""
SIMULATED, PERSON = "simulated", "person"
MODES = (SIMULATED, PERSON)
"""the operator modes of `OperatorConfig.mode` (a replayed log is the third operator: `gvdn.dialog.replayed_operator`)"""
PERSON_NOISE = 0.05
"""the slot and intent error of ``--operator person`` (TC-Bot's usual ``--slot_err_prob`` and
``--intent_err_prob``: a person mishears too)"""
REPRESENTATIVE_HEADING = 0
REPRESENTATIVE_ELEVATION = 1


@dataclass(frozen=True)
class OperatorConfig:
    """The operator's limits (paper A.2)."""

    max_commands: int = MAX_COMMANDS
    """commands informed at most ("no more than 3", A.2)"""
    max_turns: int = MAX_TURNS
    """dialog turns at most ("the max dialog turns are set 20", A.2)"""
    slot_error: float = 0.0
    """probability that the object the operator hears in an ``inform`` is replaced by a random
    category of the vocabulary (TC-Bot's ``--slot_err_prob``; 0: the paper's semantic level,
    `gvdn.dialog.hearing`)"""
    intent_error: float = 0.0
    """probability that the act the operator hears is replaced by a random robot act (TC-Bot's
    ``--intent_err_prob``; 0: the paper's semantic level)"""
    mode: str = SIMULATED
    """who answers: ``simulated`` (the paper's operator, A.2) or ``person`` (a person-like one:
    a repeated sentence gets ``you_just_said``; `PersonLikeOperator`, docs/dialog.md §11)"""
    vocabulary: str = OBJECTS
    """which labels the robot can say and the operator's map holds: ``objects`` (only objects a
    person can place, `gvdn.dialog.vocabulary`) or ``reverie`` (every REVERIE label, as runs
    made before it; a saved config without this key is read so)"""

    def __post_init__(self) -> None:
        check_ranges(self, max_commands=f"[1, {MAX_COMMANDS_BOUND}]",
                     max_turns=f"[1, {MAX_TURNS_BOUND}]", slot_error="[0, 1]",
                     intent_error="[0, 1]")  # fmt: skip
        check_rule(self.vocabulary)
        if self.mode not in MODES:
            raise FieldError("mode", f"must be one of {', '.join(MODES)}, got {self.mode!r}")

    @property
    def mishears(self) -> bool:
        """Whether the NLU error model is on."""
        return self.slot_error > 0.0 or self.intent_error > 0.0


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


# -- the reply rule, shared by `Operator` and the batched `gvdn.dialog.batch.DialogBatch` ------

GREETING, REQUEST, COMMANDS, NOT_CLEAR, WELCOME, CLOSING, REPEAT, YOU_JUST_SAID = range(8)
"""what the operator answers: the codes of `reply_code`"""
REPLY_ACTS: tuple[str, ...] = (
    "greeting", "request", "inform", "not_clear", "welcome", "closing", "request", "you_just_said"
)  # fmt: skip
"""reply code → the operator act it answers with (COMMANDS: an inform of the room and commands;
REPEAT: the last act again, a request before any), for `Operator` and `DialogBatch` alike"""

def _reply_rule(kind: str, n_left: int) -> int:
    """The operator's reply to a robot act of ``kind`` with ``n_left`` (0, 1 or 2 = several)
    candidate rooms left after the act (an inform has already narrowed them):

    * ``inform``: one room left → commands; none → not_clear; several → request(object);
    * ``greeting`` → greeting + request(object); ``thanks`` → welcome; ``closing`` → closing;
    * ``not_clear`` → the last act again; ``you_just_said`` → its slots again;
    * ``request_next_act``: one room left (a one-room house) → commands, else as ``ok``;
    * ``ok``: request(object), or not_clear when no room is left.
    """
    ask = NOT_CLEAR if n_left == 0 else REQUEST
    if kind == "inform":
        return COMMANDS if n_left == 1 else ask
    if kind == "request_next_act" and n_left == 1:
        return COMMANDS
    fixed = {"greeting": GREETING, "closing": CLOSING, "thanks": WELCOME,
             "not_clear": REPEAT, "you_just_said": YOU_JUST_SAID}  # fmt: skip
    return fixed.get(kind, ask)


REPLY_TABLE = np.array([[_reply_rule(k, n) for n in range(3)] for k in ROBOT_ACTS], dtype=np.int64)
"""``REPLY_TABLE[kind, min(n_left, 2)]``: `_reply_rule` for every robot act (ROBOT_ACTS order)"""


def reply_code(kind: Any, n_left: Any) -> Any:
    """The operator's reply code to robot acts of ``kind`` (index in ROBOT_ACTS) given the
    candidate rooms left (`_reply_rule`); ints or numpy arrays alike, so that both operators
    (`Operator` and the batched one) apply the one rule."""
    code = REPLY_TABLE[kind, np.minimum(n_left, 2)]
    return code if np.ndim(code) else int(code)


ASK_FOR_OBJECTS = DialogAct("request", request_slots=("object",))


def operator_act(name: str, last: DialogAct | None) -> DialogAct:
    """The operator's frame for a reply other than commands, given its previous frame."""
    if name == "greeting":
        return DialogAct("greeting", request_slots=("object",))
    if name == "request":
        return ASK_FOR_OBJECTS
    if name == "you_just_said":
        last = last or ASK_FOR_OBJECTS
        return DialogAct("you_just_said", last.inform_slots, last.request_slots)
    return DialogAct(name)


def dialog_success(believed: Any, true_room: Any, n_commands: Any) -> Any:
    """A dialog succeeded: the operator settled on the robot's true room and gave commands
    (docs/design.md §5). Ints or numpy arrays alike: `Operator` and `DialogBatch` apply it."""
    return (believed == true_room) & (n_commands > 0)


def dialog_over(ended_by_operator: Any, turn: Any, max_turns: int) -> Any:
    """A dialog is over when the operator ended it (commands or closing) or after
    ``max_turns`` turns (ints or numpy arrays alike: `DialogSession` and `DialogBatch`)."""
    return ended_by_operator | (turn >= max_turns)


def commands_table(
    house: House, target: Target, limit: int = MAX_COMMANDS
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For every pose, the first ``limit`` actions of the operator's shortest path to the
    target, padded with -1, and their number (0: unreachable, or already at a target pose).

    The path is `gvdn.world.paths.shortest_path`'s: at each pose the lowest-numbered action
    that brings the target one action closer. Cached on the house per (target, limit).
    """
    key = ("commands_table", target, limit)
    if key in house.cache:
        return house.cache[key]
    table = transitions(house)
    best = optimal_actions(table, target.distance)
    dist = target.distance.astype(np.int64)
    n = house.n_poses
    actions = np.full((n, limit), -1, dtype=np.int64)
    lengths = np.minimum(np.where(dist >= UNREACHABLE, 0, dist), limit)
    pose = np.arange(n)
    for step in range(limit):
        go = lengths > step
        actions[go, step] = best[pose[go]]
        pose = np.where(go, table.next_pose[pose, np.maximum(actions[:, step], 0)], pose)
    house.cache[key] = (actions, lengths)
    return actions, lengths


def plan_commands(house: House, target: Target, from_pose: int | None, limit: int) -> list[str]:
    """The first ``limit`` actions of a shortest path to the target (names), [] if none."""
    if from_pose is None:
        return []
    actions, lengths = commands_table(house, target, limit)
    return [MOVE_NAMES[a] for a in actions[from_pose, : lengths[from_pose]].tolist()]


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
        return bool(dialog_success(self.believed_room, self.true_room, len(self.commands)))

    def reply(self, act: DialogAct) -> DialogAct:
        """The operator's answer to one robot act (the dialog may end: see `done`)."""
        if self.done:
            raise RuntimeError("the operator has ended this dialog")
        answer = self._answer(act)
        self.last_act = answer
        return answer

    def _answer(self, act: DialogAct) -> DialogAct:
        """The simulated operator's rule (`reply_code`); subclasses answer otherwise (a person,
        a logged person)."""
        if act.act == "inform":
            category = str(act.inform_slots.get("object", ""))
            self.candidates &= room_masks(self.house).get(category, 0)
        code = reply_code(ROBOT_ACTS.index(act.act), self.candidates.bit_count())
        if code == COMMANDS:
            return self._give_commands(self.candidates.bit_length() - 1)
        if code == CLOSING:
            self.done = True
        if code == REPEAT:
            return self.last_act or ASK_FOR_OBJECTS
        return operator_act(REPLY_ACTS[code], self.last_act)

    def _give_commands(self, room: int) -> DialogAct:
        self.believed_room = room
        start = self.robot_pose if room == self.true_room else representative_pose(self.house, room)
        self.commands = plan_commands(self.house, self.target, start, self.config.max_commands)
        self.done = True
        label = self.house.rooms[room].name
        return DialogAct("inform", {"room": label, "commands": tuple(self.commands)})


@dataclass
class PersonLikeOperator(Operator):
    """The simulated operator as a person would answer (``mode = "person"``, docs/dialog.md §11).

    It reads only what the robot's sentence says and names a room only when the objects said so
    far fit exactly one room of the plan as drawn, the simulated operator's rule, since the page
    draws the same map over the same vocabulary. Where a person differs from the paper's
    operator: a sentence the robot already said in this dialog is answered ``you_just_said``
    (the simulated operator answers a repeated inform with ``request(object)`` again, which a
    learned dialog can repeat until the turn limit). ``--operator person`` also turns on
    TC-Bot's mishearing (`PERSON_NOISE`). `gvdn.dialog.batch.DialogBatch` plays the same rule.
    """

    said: set[str] = field(default_factory=set)
    """the names of what the operator heard the robot say in this dialog"""

    def _answer(self, act: DialogAct) -> DialogAct:
        if act.name in self.said:
            return operator_act("you_just_said", self.last_act)
        self.said.add(act.name)
        return super()._answer(act)


def operator_class(config: OperatorConfig) -> type[Operator]:
    """The operator of a config's mode (simulated or person-like)."""
    return PersonLikeOperator if config.mode == PERSON else Operator


def localization_error_m(house: House, believed: NDArray[np.int64], true_room: NDArray[np.int64],
                         viewpoints: NDArray[np.int64]) -> NDArray[np.float64]:  # fmt: skip
    """DialNav's localization error of dialogs (scoring only: it reads the truth): per row, how
    far in metres along the house's graph the operator's room guess is from the robot, 0 where it
    guessed the robot's room, the path from the robot's viewpoint to the guessed room's
    representative viewpoint otherwise; NaN where it settled on no room, or the guess cannot be
    reached."""
    out = np.full(len(believed), np.nan)
    settled = believed >= 0
    out[settled & (believed == true_room)] = 0.0
    for r in np.flatnonzero(settled & (believed != true_room)).tolist():
        pose = representative_pose(house, int(believed[r]))
        if pose is not None:
            d = float(geodesic_m(house)[int(viewpoints[r]), pose // N_VIEWS])
            out[r] = d if np.isfinite(d) else np.nan
    return out
