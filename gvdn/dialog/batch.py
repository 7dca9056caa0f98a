"""Many dialogs at once, as arrays: the operator and the dialog state for the training loop.

`DialogSession` plays one dialog with objects (acts as `DialogAct` frames, a transcript); the
training loop plays hundreds per step, where that costs more than learning. `DialogBatch`
plays them with array operations and the *same* rules, each one function that both call: the
operator's choice of reply is `gvdn.dialog.operator.reply_code` and its act `REPLY_ACTS`, the
candidate rooms shrink by `room_masks`, commands come from the operator's plan table
(`commands_table`), a dialog ends by `dialog_over`, succeeds by `dialog_success` and is
scored by `gvdn.dialog.session.turn_reward`, the state vector is written by
`gvdn.dialog.state.encode_turns`, and mishearing is `gvdn.dialog.hearing.hear`. A test plays every script of a hand-written operator (docs/design.md §5)
through both and compares replies, states, rewards and outcomes.

Rows are dialogs; `start` adds dialogs from robot poses, `step` plays one robot act in each
given dialog. With ``record=True`` a row also keeps its transcript (as `DialogAct` pairs), so
that evaluation and the demo can narrate what was said.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.acts import (
    OPERATOR_ACTS,
    ROBOT_ACTS,
    SLOTLESS_ROBOT_ACTS,
    SLOTS,
    DialogAct,
    robot_actions,
)
from gvdn.dialog.hearing import BatchHearing
from gvdn.dialog.operator import (
    CLOSING,
    COMMANDS,
    PERSON,
    REPEAT,
    REPLY_ACTS,
    YOU_JUST_SAID,
    OperatorConfig,
    commands_table,
    dialog_over,
    dialog_success,
    operator_act,
    reply_code,
    representative_pose,
    room_masks,
)
from gvdn.dialog.session import DialogResult, DialogRewards, turn_reward
from gvdn.dialog.state import StateLayout, encode_turns, size_ranks, slot_bits, visible_categories
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import Target

_OP_INDEX = {name: i for i, name in enumerate(OPERATOR_ACTS)}
_SLOT_BIT = {name: 1 << i for i, name in enumerate(SLOTS)}


@dataclass(frozen=True)
class HouseDialogTables:
    """Per-house arrays the batched operator reads (built once and cached on the house)."""

    kind: NDArray[np.int64]
    """robot action → index of its act in ROBOT_ACTS"""
    category: NDArray[np.int64]
    """robot action → its inform category index, -1 for a slotless act"""
    room_has: NDArray[np.bool_]
    """(categories, rooms): which rooms hold an object of each category (the operator's map)"""
    visible: NDArray[np.bool_]
    """(viewpoints, categories): Objs, what the robot sees from each viewpoint"""
    representative: NDArray[np.int64]
    """room → the pose the operator plans from, -1 for a room without one"""


def dialog_tables(
    house: House,
    vocabulary: tuple[str, ...] | None = None,
    perception: str | Perception | None = None,
) -> HouseDialogTables:
    """The house's batched-operator tables over a vocabulary (default: the house's own under the
    objects rule; a run across houses uses the union of theirs) and what a perception sees,
    cached on the house."""
    vocabulary = dialog_vocabulary(house) if vocabulary is None else tuple(vocabulary)
    perception = make_perception(perception)
    key = ("dialog_tables", vocabulary, perception)
    if key in house.cache:
        return house.cache[key]
    acts = robot_actions(vocabulary)
    vocab = {c: i for i, c in enumerate(vocabulary)}
    kind = np.array([ROBOT_ACTS.index(a.act) for a in acts], dtype=np.int64)
    category = np.array(
        [vocab.get(str(a.inform_slots.get("object")), -1) if a.act == "inform" else -1 for a in acts],
        dtype=np.int64,
    )
    n_rooms = len(house.rooms)
    masks = room_masks(house)
    room_has = np.array(
        [[bool(masks.get(c, 0) >> r & 1) for r in range(n_rooms)] for c in vocabulary],
        dtype=bool,
    ).reshape(len(vocab), n_rooms)
    visible = np.zeros((house.n_viewpoints, len(vocab)), dtype=bool)
    for v in range(house.n_viewpoints):
        visible[v, [vocab[c] for c in visible_categories(house, v, perception) if c in vocab]] = True
    representative = np.array(
        [-1 if (p := representative_pose(house, r)) is None else p for r in range(n_rooms)],
        dtype=np.int64,
    )
    tables = HouseDialogTables(kind, category, room_has, visible, representative)
    house.cache[key] = tables
    return tables


_KIND = {name: i for i, name in enumerate(ROBOT_ACTS)}
_CODE_ACT = np.array([_OP_INDEX[name] for name in REPLY_ACTS])
"""reply code → operator act (`REPLY_ACTS`; REPEAT's entry is replaced by the act it repeats)"""
_CODE_SLOTS = np.array(
    [slot_bits(DialogAct("inform", {"room": "", "commands": ()}) if code == COMMANDS
               else operator_act(name, None)) for code, name in enumerate(REPLY_ACTS)],
    dtype=np.int64,
)  # fmt: skip
"""reply code → the slot bits of its act (`operator_act`'s frames; REPEAT's and YOU_JUST_SAID's
are replaced by those of the act they repeat)"""


class DialogBatch:
    """Up to ``capacity`` dialogs between robots and the operator, played with arrays."""

    def __init__(
        self,
        house: House,
        targets: list[Target],
        capacity: int,
        config: OperatorConfig | None = None,
        rewards: DialogRewards | None = None,
        record: bool = False,
        vocabulary: tuple[str, ...] | None = None,
        viewpoint_offset: int = 0,
        perception: str | Perception | None = None,
    ) -> None:
        self.house = house
        self.targets = targets
        self.config = config or OperatorConfig()
        self.rewards = rewards or DialogRewards()
        self.record = record
        self.vocabulary = (dialog_vocabulary(house, self.config.vocabulary) if vocabulary is None
                           else tuple(vocabulary))  # fmt: skip
        self.acts = robot_actions(self.vocabulary)
        self.names = tuple(a.name for a in self.acts)
        self.viewpoint_offset = viewpoint_offset
        """added to the viewpoints of `context` (a run across houses numbers them globally)"""
        self.perception = make_perception(perception)
        self.tables = dialog_tables(house, self.vocabulary, self.perception)
        self.layout = StateLayout(len(self.vocabulary), self.config.max_turns)
        self.hearing = BatchHearing(self.config, len(self.vocabulary))
        """what the operator hears (`gvdn.dialog.hearing`); give it one generator per stream
        (``hearing.rngs``) when the config's NLU errors are on"""
        self._plans: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
        n_rooms, n_cat = len(house.rooms), len(self.vocabulary)
        m = capacity
        self.candidates = np.zeros((m, n_rooms), dtype=bool)
        self.informed = np.zeros((m, n_cat), dtype=bool)
        self.op_act = np.full(m, -1, dtype=np.int64)
        """the operator's last act (index in OPERATOR_ACTS), -1 before the first turn"""
        self.op_slots = np.zeros(m, dtype=np.int64)
        """bit mask over SLOTS of the operator's last act"""
        self.turn = np.zeros(m, dtype=np.int64)
        self.done = np.ones(m, dtype=bool)
        self.ended_by_operator = np.zeros(m, dtype=bool)
        self.believed = np.full(m, -1, dtype=np.int64)
        self.commands = np.full((m, self.config.max_commands), -1, dtype=np.int64)
        self.n_commands = np.zeros(m, dtype=np.int64)
        self.pose = np.zeros(m, dtype=np.int64)
        self.target = np.zeros(m, dtype=np.int64)
        self.stream = np.zeros(m, dtype=np.int64)
        """each row's random stream (its seed in a group): what the operator mishears"""
        self.true_room = np.zeros(m, dtype=np.int64)
        self.person = self.config.mode == PERSON
        """the person-like operator: a repeated sentence is answered ``you_just_said``"""
        self.said = np.zeros((m, len(self.acts) if self.person else 0), dtype=bool)
        """(rows, actions): what the operator heard each row's robot say (person-like only)"""
        self.spoken = np.zeros((m, len(self.acts)), dtype=bool)
        """(rows, actions): what each row's robot said in its dialog (any operator)"""
        self.repeats = np.zeros(m, dtype=np.int64)
        """each row's robot turns that repeat an act it already said in this dialog"""
        self.objs_by_size = False
        """the state's Objs hold each seen category's size rank (`gvdn.dialog.state.size_ranks`)
        instead of 1: set by whoever plays a dialog agent that reads it
        (`gvdn.agents.dqn.reads_size_rank`)"""
        self._size_rank: NDArray[np.float32] | None = None
        self.total_reward = np.zeros(m)
        self.vectors = np.zeros((m, self.layout.dim), dtype=np.float32)
        self.history: list[list[str]] = [[] for _ in range(m)]
        self.transcripts: list[list[tuple[str, DialogAct]]] = [[] for _ in range(m)]
        self._last_acts: list[DialogAct | None] = [None] * m

    @property
    def capacity(self) -> int:
        """Rows available."""
        return len(self.done)

    @property
    def viewpoints(self) -> NDArray[np.int64]:
        """Each row's robot viewpoint index."""
        return self.pose // N_VIEWS

    def start(
        self,
        rows: NDArray[np.int64],
        poses: NDArray[np.integer],
        targets: NDArray[np.integer],
        streams: NDArray[np.integer] | None = None,
    ) -> None:
        """Begin dialogs in ``rows``: robots at ``poses`` asking the way to ``targets``; each
        row's mishearing draws from ``hearing.rngs[streams[i]]`` (default stream 0)."""
        lay = self.layout
        viewpoints = np.asarray(poses) // N_VIEWS
        self.pose[rows] = poses
        self.target[rows] = targets
        self.stream[rows] = 0 if streams is None else streams
        self.true_room[rows] = [self.house.viewpoints[v].region for v in viewpoints]
        self.candidates[rows] = True
        self.informed[rows] = False
        self.said[rows] = False
        self.spoken[rows] = False
        self.repeats[rows] = 0
        self.op_act[rows] = -1
        self.op_slots[rows] = 0
        self.turn[rows] = 0
        self.done[rows] = False
        self.ended_by_operator[rows] = False
        self.believed[rows] = -1
        self.commands[rows] = -1
        self.n_commands[rows] = 0
        self.total_reward[rows] = 0.0
        vec = self.vectors
        vec[rows] = 0.0
        objs = self.size_rank if self.objs_by_size else self.tables.visible
        vec[rows, lay.objs : lay.objs + lay.n_categories] = objs[viewpoints]
        vec[rows, lay.turn] = 1.0
        for r in rows.tolist():
            self.history[r] = []
            self.transcripts[r] = []
            self._last_acts[r] = None

    @property
    def size_rank(self) -> NDArray[np.float32]:
        """(viewpoints, categories): Objs graded by size (`gvdn.dialog.state.size_ranks`), 0
        where not seen; built on first use, so that only runs that read it pay for it."""
        if self._size_rank is None:
            index = {c: i for i, c in enumerate(self.vocabulary)}
            table = np.zeros(self.tables.visible.shape, dtype=np.float32)
            for v in range(self.house.n_viewpoints):
                seen = [index[c] for c in visible_categories(self.house, v, self.perception) if c in index]
                table[v, seen] = size_ranks(len(seen))
            self._size_rank = table
        return self._size_rank

    def step(self, rows: NDArray[np.int64], actions: NDArray[np.int64]) -> NDArray[np.float64]:
        """Play one robot act in each of ``rows`` (all still running); return each reward."""
        t = self.tables
        self.repeats[rows] += self.spoken[rows, actions]
        self.spoken[rows, actions] = True
        kind = t.kind[actions]
        category = t.category[actions]
        heard_kind, heard_category = kind, category
        if self.hearing.active:
            heard_kind, heard_category = self.hearing(kind, category, self.stream[rows])
        informs = heard_kind == _KIND["inform"]
        if informs.any():
            narrowed = rows[informs]
            self.candidates[narrowed] &= t.room_has[heard_category[informs]]
        n_left = self.candidates[rows].sum(axis=1)
        code = reply_code(heard_kind, n_left)
        if self.person:
            heard = np.where(informs, len(SLOTLESS_ROBOT_ACTS) + heard_category, heard_kind)
            code = np.where(self.said[rows, heard], YOU_JUST_SAID, code)
            self.said[rows, heard] = True
        self._reply(rows, code)
        self.turn[rows] += 1
        over = dialog_over(self.ended_by_operator[rows], self.turn[rows], self.config.max_turns)
        self.done[rows[over]] = True
        reward = turn_reward(self.rewards, over, self.success[rows])
        self.total_reward[rows] += reward
        self._encode(rows, kind, category)
        if self.record:
            self._transcribe(rows, actions)
        return reward

    @property
    def success(self) -> NDArray[np.bool_]:
        """Per row: the operator found the robot's true room and gave commands."""
        return dialog_success(self.believed, self.true_room, self.n_commands)

    # -- the operator's reply ----------------------------------------------------------------

    def _reply(self, rows: NDArray[np.int64], code: NDArray[np.int64]) -> None:
        prev_act, prev_slots = self.op_act[rows], self.op_slots[rows]
        act = _CODE_ACT[code]
        slots = _CODE_SLOTS[code]
        never_spoke = prev_act < 0
        repeat = code == REPEAT
        act[repeat] = np.where(never_spoke[repeat], _OP_INDEX["request"], prev_act[repeat])
        slots[repeat] = np.where(never_spoke[repeat], _SLOT_BIT["object"], prev_slots[repeat])
        echo = code == YOU_JUST_SAID
        slots[echo] = np.where(never_spoke[echo], _SLOT_BIT["object"], prev_slots[echo])
        give = code == COMMANDS
        if give.any():
            self._give_commands(rows[give])
        self.ended_by_operator[rows] |= give | (code == CLOSING)
        self.op_act[rows] = act
        self.op_slots[rows] = slots

    def _give_commands(self, rows: NDArray[np.int64]) -> None:
        room = self.candidates[rows].argmax(axis=1)
        self.believed[rows] = room
        start = np.where(room == self.true_room[rows], self.pose[rows], self.tables.representative[room])
        for target in np.unique(self.target[rows]).tolist():
            mine = self.target[rows] == target
            actions, lengths = self._plan(target)
            plan_from = start[mine]
            known = plan_from >= 0
            picked = rows[mine]
            self.commands[picked] = np.where(known[:, None], actions[np.maximum(plan_from, 0)], -1)
            self.n_commands[picked] = np.where(known, lengths[np.maximum(plan_from, 0)], 0)

    def _plan(self, target: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The operator's plan table of one target (of this house), built on first use."""
        if target not in self._plans:
            self._plans[target] = commands_table(self.house, self.targets[target], self.config.max_commands)
        return self._plans[target]

    # -- the state vector (gvdn.dialog.state's layout) ---------------------------------------

    def _encode(self, rows: NDArray[np.int64], kind: NDArray[np.int64], category: NDArray[np.int64]) -> None:
        encode_turns(self.vectors, rows, self.layout, self.op_act[rows], self.op_slots[rows], kind,
                     self.turn[rows], category)  # fmt: skip
        informs = category >= 0
        self.informed[rows[informs], category[informs]] = True

    # -- records -------------------------------------------------------------------------------

    def _transcribe(self, rows: NDArray[np.int64], actions: NDArray[np.int64]) -> None:
        acts, names = self.acts, self.names
        for r, a in zip(rows.tolist(), actions.tolist(), strict=True):
            self.history[r].append(names[a])
            reply = self._operator_dialog_act(r)
            self.transcripts[r] += [("robot", acts[a]), ("operator", reply)]
            self._last_acts[r] = reply

    def _operator_dialog_act(self, row: int) -> DialogAct:
        name = OPERATOR_ACTS[int(self.op_act[row])]
        last = self._last_acts[row]
        if name == "inform":
            room = self.house.rooms[int(self.believed[row])].name
            return DialogAct("inform", {"room": room, "commands": self.command_names(row)})
        return operator_act(name, last)

    def command_names(self, row: int) -> tuple[str, ...]:
        """A row's commands as move names."""
        return tuple(MOVE_NAMES[a] for a in self.commands[row, : self.n_commands[row]].tolist())

    def result(self, row: int) -> DialogResult:
        """The outcome of one row's dialog (with its transcript when recording)."""
        believed = int(self.believed[row])
        return DialogResult(
            commands=self.command_names(row),
            success=bool(self.success[row]),
            believed_room=None if believed < 0 else believed,
            true_room=int(self.true_room[row]),
            turns=int(self.turn[row]),
            transcript=tuple(self.transcripts[row]),
            total_reward=float(self.total_reward[row]),
            candidate_rooms=tuple(np.flatnonzero(self.candidates[row]).tolist()),
        )

    def context(self, rows: NDArray[np.int64]) -> dict[str, Any]:
        """What a rule-based robot policy reads besides the vector, for ``rows``."""
        return {"viewpoints": self.viewpoints[rows] + self.viewpoint_offset, "turns": self.turn[rows]}


@dataclass
class PlayedTurn:
    """One turn of the dialogs of one batch, as `play_lockstep` played it."""

    part: int
    """the index of the batch in the parts given"""
    rows: NDArray[np.int64]
    states: NDArray[np.float32]
    actions: NDArray[np.int64]
    rewards: NDArray[np.float64]
    next_states: NDArray[np.float32]
    done: NDArray[np.bool_]


class LockstepRows(Protocol):
    """What `play_lockstep` reads of a batch: a `DialogBatch`, or the sessions of operators that
    are objects (`gvdn.dialog.session_batch.SessionBatch`)."""

    vectors: NDArray[np.float32]
    done: NDArray[np.bool_]

    def context(self, rows: NDArray[np.int64]) -> dict[str, Any]: ...

    def step(self, rows: NDArray[np.int64], actions: NDArray[np.int64]) -> NDArray[np.float64]: ...


def play_lockstep(
    parts: Sequence[tuple[LockstepRows, NDArray[np.int64], NDArray[np.int64]]],
    act: Callable[[NDArray[np.float32], NDArray[np.int64], dict[str, Any]], NDArray[np.int64]],
) -> list[PlayedTurn]:
    """The one batched dialog loop: the started dialogs of every ``(batch, rows, seeds)`` part
    (a house's batch, its rows, each batch row's seed), turn by turn, every batch's live
    dialogs in one ``act(states, seeds, context)`` call per turn (one batch across houses, not
    one call per house). Returns the turns in the order played: turn by turn, part by part.
    Training, the TC-Bot schedule's offline dialogs and the dialog probes all play through it;
    one dialog is a batch of one."""
    active = [np.asarray(rows, dtype=np.int64) for _, rows, _ in parts]
    played: list[PlayedTurn] = []
    while True:
        live = [i for i, a in enumerate(active) if a.size]
        if not live:
            return played
        states = [parts[i][0].vectors[active[i]].copy() for i in live]
        seeds = np.concatenate([parts[i][2][active[i]] for i in live])
        contexts = [parts[i][0].context(active[i]) for i in live]
        context = {k: np.concatenate([c[k] for c in contexts]) for k in contexts[0]}
        acts = np.asarray(act(np.concatenate(states), seeds, context), dtype=np.int64)
        start = 0
        for i, s in zip(live, states, strict=True):
            batch, rows = parts[i][0], active[i]
            mine = acts[start : start + len(rows)]
            start += len(rows)
            rewards = batch.step(rows, mine)
            played.append(PlayedTurn(i, rows, s, mine, rewards, batch.vectors[rows].copy(), batch.done[rows].copy()))
            active[i] = rows[~batch.done[rows]]
