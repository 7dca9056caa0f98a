"""Rows of `DialogSession` objects read as a `DialogBatch`, for operators that are objects.

`gvdn.dialog.batch.DialogBatch` plays the simulated and the person-like operator as array rules;
an operator that is an object answering one act at a time (the logged people of
`gvdn.dialog.replayed_operator`, any `gvdn.dialog.session.OperatorFactory`) cannot be written
so. `SessionBatch` keeps one `DialogSession` per row and exposes what
`gvdn.dialog.batch.play_lockstep` and the coordinator read of a batch (``vectors``, ``done``,
``step``, ``context``, the outcome columns, ``result``), so that those dialogs too play through
the one batched loop: one decision of the dialog agent per turn over every live row.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.session import DialogResult, DialogRewards, DialogSession, OperatorFactory
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_INDEX
from gvdn.world.perception import Perception
from gvdn.world.task import Target


class SessionBatch:
    """``capacity`` rows of dialogs of one house, each a `DialogSession` with an operator from
    ``factory``; rows, poses and targets are as `DialogBatch.start` takes them."""

    record = True
    """a session always keeps its transcript (`result` holds it)"""

    def __init__(
        self,
        house: House,
        targets: Sequence[Target],
        capacity: int,
        config: OperatorConfig,
        rewards: DialogRewards,
        factory: OperatorFactory,
        *,
        perception: Perception,
        objs_by_size: bool = False,
        hearing: Sequence[np.random.Generator] = (),
    ) -> None:
        self.house, self.targets, self.config, self.rewards = house, targets, config, rewards
        self.factory, self.perception, self.objs_by_size = factory, perception, objs_by_size
        self.hearing = list(hearing)
        """one generator per stream for what the operator mishears (when its errors are on)"""
        self.sessions: dict[int, DialogSession] = {}
        self.vectors = np.zeros((capacity, 0), dtype=np.float32)
        """(rows, state size): each row's dialog state, sized at the first `start`"""
        self.done = np.ones(capacity, dtype=bool)
        self.turn = np.zeros(capacity, dtype=np.int64)
        self.viewpoints = np.zeros(capacity, dtype=np.int64)
        self.success = np.zeros(capacity, dtype=bool)
        self.believed = np.full(capacity, -1, dtype=np.int64)
        self.true_room = np.zeros(capacity, dtype=np.int64)
        """each row's true room, kept with the outcome when its dialog ends"""
        self.repeats = np.zeros(capacity, dtype=np.int64)
        self.commands = np.full((capacity, config.max_commands), -1, dtype=np.int64)
        self.n_commands = np.zeros(capacity, dtype=np.int64)

    def start(self, rows: NDArray[np.int64], poses: NDArray[np.integer], targets: NDArray[np.integer],
              streams: NDArray[np.integer] | None = None) -> None:  # fmt: skip
        """Begin a session in each of ``rows``: a robot at ``poses`` asking the way to ``targets``."""
        streams = np.zeros(len(rows), dtype=np.int64) if streams is None else np.asarray(streams)
        for r, pose, t, s in zip(rows.tolist(), np.asarray(poses).tolist(), np.asarray(targets).tolist(),
                                 streams.tolist(), strict=True):  # fmt: skip
            rng = self.hearing[s] if self.hearing else None
            session = DialogSession(self.house, self.targets[t], int(pose), self.config, self.rewards, self.factory,
                                    perception=self.perception, rng=rng, objs_by_size=self.objs_by_size)  # fmt: skip
            self.sessions[r] = session
            state = session.observation()
            if self.vectors.shape[1] != state.size:
                self.vectors = np.zeros((len(self.done), state.size), dtype=np.float32)
            self.vectors[r] = state
            self.done[r], self.turn[r], self.viewpoints[r] = False, 0, int(pose) // N_VIEWS
            self.success[r], self.believed[r], self.repeats[r], self.n_commands[r] = False, -1, 0, 0
            self.commands[r] = -1

    def context(self, rows: NDArray[np.int64]) -> dict[str, Any]:
        """What a rule-based robot policy reads besides the vector (`DialogBatch.context`)."""
        return {"viewpoints": self.viewpoints[rows], "turns": self.turn[rows]}

    def step(self, rows: NDArray[np.int64], actions: NDArray[np.int64]) -> NDArray[np.float64]:
        """Play one robot act in each of ``rows`` (all still running); return each reward."""
        rewards = np.zeros(len(rows))
        for i, (r, a) in enumerate(zip(rows.tolist(), actions.tolist(), strict=True)):
            session = self.sessions[r]
            rewards[i] = session.step(int(a))
            self.vectors[r] = session.observation()
            self.turn[r] = session.state.turn
            if session.done:
                self.done[r] = True
                self._keep(r, session.result())
        return rewards

    def _keep(self, row: int, result: DialogResult) -> None:
        self.success[row] = result.success
        self.believed[row] = -1 if result.believed_room is None else result.believed_room
        self.true_room[row] = result.true_room
        self.repeats[row] = result.repeated_turns
        n = min(len(result.commands), self.commands.shape[1])
        self.commands[row, :n] = [MOVE_INDEX[c] for c in result.commands[:n]]
        self.n_commands[row] = n

    def result(self, row: int) -> DialogResult:
        """The outcome of one row's dialog, with its transcript."""
        return self.sessions[row].result()
