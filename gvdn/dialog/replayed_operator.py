"""Logged human operators replayed as the operator of an evaluation (``--operator-log``).

What replay means, precisely. A person playing the operator sees the map, the target and the
dialog so far — never the robot's pose — so their answer is a function of (house, target,
dialog so far) and their own judgement. A log of such dialogs is an empirical model of that
function, and `ReplayOperator` answers with it:

1. At the start of a dialog the candidates are the logged dialogs of the same scan and target.
2. Each robot act: keep the candidates whose next logged robot act is the same act (after the
   same earlier turns); if any is left, draw one uniformly (a seeded generator) and answer what
   that person answered. Candidates that answered differently are dropped, so the dialog so far
   always agrees with every remaining candidate: the answers come from the empirical
   distribution of the logged people's answers given the same dialog so far.
3. A logged room answer is planned anew, as docs/design.md §5 plans it: from the robot's true pose in the
   evaluation if that room is the robot's room, else from the room's representative pose. So a
   person who named the right room for a robot at another pose still gives correct commands.
4. When no logged dialog matches (the robot said what no logged robot said at that point), the
   simulated operator takes over for the rest of the dialog, with the candidate rooms that the
   robot's informs so far leave. `ReplayStats` counts replayed and fallback turns, so an
   evaluation says how much of it was human.

A dialog with the robot's ``closing`` ends after the answer, as with a person (`HumanOperator`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gvdn.dialog.acts import DialogAct
from gvdn.dialog.human import answer_act
from gvdn.dialog.operator import Operator, OperatorConfig, room_masks
from gvdn.dialog.operator_log import LoggedDialog
from gvdn.errors import DataError
from gvdn.world.house import House
from gvdn.world.task import Target

Script = tuple[tuple[str, str | int], ...]
"""a logged dialog as (robot act, answer) pairs"""


@dataclass
class ReplayStats:
    """How much of an evaluation's operator was replayed from the log."""

    dialogs: int = 0
    dialogs_with_fallback: int = 0
    replayed_turns: int = 0
    fallback_turns: int = 0

    def as_dict(self) -> dict[str, int]:
        """Plain numbers (for JSON)."""
        return dict(self.__dict__)


@dataclass
class ReplayOperator(Operator):
    """One dialog's operator answering from logged human dialogs (module docstring)."""

    pool: list[Script] = field(default_factory=list)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    stats: ReplayStats = field(default_factory=ReplayStats)
    turn: int = 0
    fell_back: bool = False

    def _answer(self, act: DialogAct) -> DialogAct:
        k, self.turn = self.turn, self.turn + 1
        if not self.fell_back:
            matches = [s for s in self.pool if len(s) > k and s[k][0] == act.name]
            if matches:
                answer = matches[int(self.rng.integers(len(matches)))][k][1]
                self.pool = [s for s in matches if s[k][1] == answer]
                self.stats.replayed_turns += 1
                self._narrow(act)
                return self._replay(act, answer)
            self.fell_back = True
            self.stats.dialogs_with_fallback += 1
        self.stats.fallback_turns += 1
        return super()._answer(act)

    def _narrow(self, act: DialogAct) -> None:
        """Track the simulated operator's candidate rooms, for a fallback later on."""
        if act.act == "inform":
            self.candidates &= room_masks(self.house).get(str(act.inform_slots.get("object")), 0)

    def _replay(self, act: DialogAct, answer: str | int) -> DialogAct:
        if isinstance(answer, int):
            return self._give_commands(answer)
        if answer == "closing" or act.act == "closing":
            self.done = True
        return answer_act(answer)


class ReplayOperators:
    """An operator factory for `gvdn.dialog.session.operators`: a `ReplayOperator` per dialog."""

    def __init__(self, dialogs: Sequence[LoggedDialog], seed: int = 0) -> None:
        self.scripts: dict[tuple[str, str], list[Script]] = {}
        for d in dialogs:
            answered = d.answered_turns
            script = tuple((t.robot_act, t.answer) for t in answered if t.answer is not None)
            if script:
                self.scripts.setdefault((d.scan, d.target), []).append(script)
        self.rng = np.random.default_rng(seed)
        self.stats = ReplayStats()

    def check_rooms(self, house: House) -> None:
        """Refuse a log whose room answers in this house name no room of it (a corrupted or
        foreign log): such dialogs would be dropped from the replay, silently simulated.

        Raises:
            DataError: naming the target, the room and the house's rooms.
        """
        n_rooms = len(house.rooms)
        for (scan, target), scripts in self.scripts.items():
            bad = [a for script in scripts for _, a in script
                   if scan == house.scan and isinstance(a, int) and not 0 <= a < n_rooms]  # fmt: skip
            if bad:
                shown = str(bad[0]) if len(str(bad[0])) <= 20 else str(bad[0])[:19] + "…"
                raise DataError(f"a logged answer for the {target} in {house.name} names room "
                                f"{shown}, which it does not have (rooms 0..{n_rooms - 1})")  # fmt: skip

    def dialogs_of(self, house: House) -> int:
        """Logged dialogs (with at least one answer) of this house."""
        return sum(len(v) for (scan, _), v in self.scripts.items() if scan == house.scan)

    def __call__(
        self, house: House, target: Target, robot_pose: int, config: OperatorConfig
    ) -> ReplayOperator:
        """The operator of one dialog."""
        n_rooms = len(house.rooms)
        pool = [
            s
            for s in self.scripts.get((house.scan, target.category), [])
            if all(not isinstance(a, int) or 0 <= a < n_rooms for _, a in s)
        ]
        self.stats.dialogs += 1
        return ReplayOperator(
            house, target, robot_pose, config, pool=pool, rng=self.rng, stats=self.stats
        )
