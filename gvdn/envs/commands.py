"""The operator's advised commands, queued per robot until executed (paper Eq. 3).

One class for N robots: the training loop's coordinator, the one-robot `FollowCommands`
wrapper (N = 1) and the web episode all use it, and `decide` is the hierarchy's precedence
(docs/design.md §14: pending commands → trigger → policy) for all of them, so the rule "a
pending command is executed before the policy decides again" lives once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from gvdn.world.navigation import DIALOG_ACTION, MOVE_INDEX

if TYPE_CHECKING:
    from gvdn.dialog.rule_policy import RuleTrigger


def decide(
    policy_actions: NDArray[np.int64],
    queues: CommandQueues | None,
    trigger: RuleTrigger | None = None,
    viewpoints: NDArray[np.int64] | None = None,
    pending: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.bool_]]:
    """The hierarchy's choice of each robot's central action: its next pending command
    (Eq. 3; popped from ``queues``), else a dialog where the RBD ``trigger`` fires at the
    robot's viewpoint, else the policy's action. Returns ``(actions, commanded, triggered)``.

    ``pending`` says who has a command when the queues live elsewhere (`AskByRule` reads it
    from the wrapped `FollowCommands`); by default it is ``queues.pending``.
    """
    actions = policy_actions.copy()
    if pending is None:
        pending = queues.pending if queues is not None else np.zeros(len(actions), dtype=bool)
    if queues is not None and pending.any():
        actions[pending] = queues.pop(pending)
    triggered = np.zeros(len(actions), dtype=bool)
    if trigger is not None:
        assert viewpoints is not None
        triggered = trigger.fire(viewpoints, pending)
        actions[triggered] = DIALOG_ACTION
    return actions, pending, triggered


class CommandQueues:
    """Per robot, the operator's commands still to execute (at most ``capacity``)."""

    _state_fields = ("actions", "length", "head")

    def __init__(self, n_envs: int, capacity: int = 3) -> None:
        self.actions = np.zeros((n_envs, max(1, capacity)), dtype=np.int64)
        self.length = np.zeros(n_envs, dtype=np.int64)
        self.head = np.zeros(n_envs, dtype=np.int64)

    @property
    def pending(self) -> NDArray[np.bool_]:
        """Which robots have a command to execute."""
        return self.head < self.length

    def remaining(self, env: int) -> int:
        """Commands robot ``env`` still has to execute."""
        return int(self.length[env] - self.head[env])

    def push(self, env: int, commands: Sequence[str | int]) -> None:
        """Queue a dialog's commands (names or action indices) for one robot, replacing any left."""
        n = min(len(commands), self.actions.shape[1])
        self.actions[env, :n] = [MOVE_INDEX[c] if isinstance(c, str) else int(c) for c in commands[:n]]
        self.length[env], self.head[env] = n, 0

    def pop(self, mask: NDArray[np.bool_]) -> NDArray[np.int64]:
        """The next command of each robot in ``mask`` (advancing their queues)."""
        idx = np.flatnonzero(mask)
        out = self.actions[idx, self.head[idx]]
        self.head[idx] += 1
        return out

    def clear(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Forget the commands of robots whose episode ended (all robots when None)."""
        mask = np.ones(len(self.length), dtype=bool) if mask is None else mask
        self.length[mask] = 0
        self.head[mask] = 0

    def state_dict(self) -> dict[str, Any]:
        """Copies of the state arrays."""
        return {name: getattr(self, name).copy() for name in self._state_fields}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the state arrays in place."""
        for name in self._state_fields:
            getattr(self, name)[:] = state[name]
