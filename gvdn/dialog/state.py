"""The dialog agent's state vector, TC-Bot style.

Layout (concatenated, float32):

====================  ===========================================================
operator act          one-hot over `OPERATOR_ACTS` (all zero before the first turn)
operator slots        multi-hot over `SLOTS`: slots the operator informed or asked
robot act             one-hot over `ROBOT_ACTS`
informed so far       multi-hot over the house vocabulary
Objs                  multi-hot over the vocabulary: every category the run's perception
                      sees from the robot's viewpoint in any of its 36 views
                      (`gvdn.world.perception`; from the central agent); graded by size
                      rank instead (``1 / (1 + rank)``, largest box first) for a dialog
                      agent with ``largest_informs`` (ours)
turn                  one-hot over the 20 turns
====================  ===========================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.acts import OPERATOR_ACTS, ROBOT_ACTS, SLOTS, DialogAct
from gvdn.dialog.operator import MAX_TURNS
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import N_VIEWS, House
from gvdn.world.perception import Perception, sightings


def state_dim(n_categories: int, max_turns: int = MAX_TURNS) -> int:
    """Size of the dialog state for a vocabulary of ``n_categories``."""
    return StateLayout(n_categories, max_turns).dim


@dataclass(frozen=True)
class StateLayout:
    """Where each part of the state vector starts (shared with `gvdn.dialog.batch`)."""

    n_categories: int
    max_turns: int = MAX_TURNS

    @property
    def robot_act(self) -> int:
        """Start of the robot act one-hot (the operator act and slots come first)."""
        return len(OPERATOR_ACTS) + len(SLOTS)

    @property
    def informed(self) -> int:
        """Start of the informed-so-far multi-hot."""
        return self.robot_act + len(ROBOT_ACTS)

    @property
    def objs(self) -> int:
        """Start of the Objs multi-hot."""
        return self.informed + self.n_categories

    @property
    def turn(self) -> int:
        """Start of the turn one-hot."""
        return self.objs + self.n_categories

    @property
    def dim(self) -> int:
        """Length of the vector."""
        return self.turn + self.max_turns


def encode_turns(
    vectors: NDArray[np.float32],
    rows: NDArray[np.int64],
    layout: StateLayout,
    op_act: NDArray[np.int64],
    op_slots: NDArray[np.int64],
    kind: NDArray[np.int64],
    turn: NDArray[np.int64],
    category: NDArray[np.int64],
) -> None:
    """Write a turn into the state vectors ``vectors[rows]``, the one encoding of a dialog
    state (`DialogState`'s one dialog, `gvdn.dialog.batch.DialogBatch`'s rows): the operator's
    act (index in OPERATOR_ACTS) and slots (bits over SLOTS), the robot's act (index in
    ROBOT_ACTS), the turn one-hot (the last entry from ``max_turns - 1`` on) and the category the
    robot informed (-1: none; informed entries are never cleared). Objs stay as they were."""
    lay, vec = layout, vectors
    vec[rows, : lay.robot_act] = 0.0  # operator act and slots
    vec[rows, lay.robot_act : lay.informed] = 0.0
    vec[rows, lay.turn : lay.turn + lay.max_turns] = 0.0
    vec[rows, op_act] = 1.0
    for bit in range(len(SLOTS)):
        has = (op_slots >> bit & 1).astype(bool)
        vec[rows[has], len(OPERATOR_ACTS) + bit] = 1.0
    vec[rows, lay.robot_act + kind] = 1.0
    vec[rows, lay.turn + np.minimum(turn, lay.max_turns - 1)] = 1.0
    informs = category >= 0
    vec[rows[informs], lay.informed + category[informs]] = 1.0


def slot_bits(act: DialogAct) -> int:
    """An act's slots (informed or requested) as bits over SLOTS."""
    bits = 0
    for slot in (*act.inform_slots, *act.request_slots):
        bits |= 1 << SLOTS.index(slot)
    return bits


_ROW = np.zeros(1, dtype=np.int64)


def size_ranks(n_seen: int) -> NDArray[np.float32]:
    """Objs graded by size, the one encoding of one dialog and a batch: ``1 / (1 + rank)`` for
    ``n_seen`` categories seen, largest box first (a dialog agent with ``largest_informs``)."""
    return (1.0 / (1.0 + np.arange(n_seen))).astype(np.float32)


def visible_categories(
    house: House, viewpoint_index: int, perception: str | Perception | None
) -> list[str]:
    """Objs: the categories a perception sees from a viewpoint in any view, largest box first
    (then by name); ``None`` is the default perception (line-of-sight)."""
    return list(sightings(house, perception).visible_categories[viewpoint_index])


class DialogState:
    """Tracks one dialog and encodes it as the state vector (kept up to date turn by turn)."""

    def __init__(
        self,
        house: House,
        robot_pose: int,
        perception: str | Perception | None,
        max_turns: int = MAX_TURNS,
        vocabulary: tuple[str, ...] | None = None,
        objs_by_size: bool = False,
    ) -> None:
        """``vocabulary``: what the robot can say (`gvdn.dialog.vocabulary`; default the objects
        rule over the house); what it sees outside it is not in its state. ``objs_by_size``:
        Objs hold each seen category's size rank, ``1 / (1 + rank)`` largest first, instead of
        1 (`size_ranks`)."""
        self.vocabulary = dialog_vocabulary(house) if vocabulary is None else tuple(vocabulary)
        self.index = _category_index(house, self.vocabulary)
        self.max_turns = max_turns
        seen = sightings(house, perception).visible_categories[robot_pose // N_VIEWS]
        self.visible = tuple(c for c in seen if c in self.index)
        self.turn = 0
        self.informed: list[str] = []
        self.robot_act: DialogAct | None = None
        self.operator_act: DialogAct | None = None
        self.layout = StateLayout(len(self.vocabulary), max_turns)
        self._vec = np.zeros(self.layout.dim, dtype=np.float32)
        objs = [self.layout.objs + self.index[c] for c in self.visible]
        self._vec[objs] = size_ranks(len(objs)) if objs_by_size else 1.0
        self._vec[self.layout.turn] = 1.0

    def update(self, robot_act: DialogAct, operator_act: DialogAct) -> None:
        """Record one turn (`encode_turns` of this one dialog)."""
        self.turn += 1
        self.robot_act, self.operator_act = robot_act, operator_act
        category = -1
        if robot_act.act == "inform":
            name = str(robot_act.inform_slots.get("object"))
            if name not in self.informed:
                self.informed.append(name)
            category = self.index[name]
        encode_turns(self._vec[None], _ROW, self.layout,
                     np.array([OPERATOR_ACTS.index(operator_act.act)]), np.array([slot_bits(operator_act)]),
                     np.array([ROBOT_ACTS.index(robot_act.act)]), np.array([self.turn]),
                     np.array([category]))  # fmt: skip

    def vector(self) -> NDArray[np.float32]:
        """The state vector (see the module docstring for its layout)."""
        return self._vec.copy()


def _category_index(house: House, vocabulary: tuple[str, ...]) -> dict[str, int]:
    key = ("category_index", vocabulary)
    if key not in house.cache:
        house.cache[key] = {c: i for i, c in enumerate(vocabulary)}
    return house.cache[key]
