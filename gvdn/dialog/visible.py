"""What the robot can tell of its own dialogs: did that dialog help? (docs/design.md §17)

A dialog *succeeds* when the operator settled on the robot's true room (`dialog_success`):
the scoring knows that, the robot cannot. A misled operator also answers with commands, and
nothing the robot hears tells them from good ones. So every part that acts on a dialog's
outcome (the ask-again trigger, the ``+memory`` "failed here" feature, the scripted
``ask-new-viewpoint`` baseline) reads `DialogHelp` instead, which sees only what the robot
sees:

* ``commands``: the dialog helped when the operator gave at least one command;
* ``executed`` (the default): ...and every command it then executed moved it as commanded (a
  command after which its pose did not change, a wall ahead or a slip, judges the dialog
  failed at the viewpoint where it was held, once the robot knows it).

The truth stays available only to named upper references (``ask-new-viewpoint-oracle``,
``oracle-dialog``), through ``rule = "oracle"``, which the scoring passes explicitly and no
config of a method can choose.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError

HELP_RULES = ("commands", "executed")
"""the visible rules a config may choose (`gvdn.experiments.config`: ``[trigger] help``)"""
ORACLE = "oracle"
"""the privileged rule: the true `dialog_success` (upper references only)"""
DEFAULT_HELP = "executed"


class DialogHelp:
    """Per robot: whether its dialogs helped, judged from what it can observe."""

    _state_fields = ("where",)

    def __init__(self, n_envs: int, rule: str = DEFAULT_HELP) -> None:
        if rule not in (*HELP_RULES, ORACLE):
            raise ConfigError(f"unknown dialog help rule {rule!r}: use {', '.join(HELP_RULES)}")
        self.rule = rule
        self.where = np.full(n_envs, -1, dtype=np.int64)
        """the viewpoint of the dialog whose commands the robot is following (-1: none)"""

    def after_dialog(self, asked: NDArray[np.bool_], n_commands: NDArray[np.int64],
                     viewpoints: NDArray[np.int64], success: NDArray[np.bool_] | None = None,
                     ) -> NDArray[np.bool_]:  # fmt: skip
        """Which of the robots that ``asked`` (at ``viewpoints``) were helped, as far as they
        can tell now: the operator gave commands (``success``: the truth, read only by the
        oracle rule)."""
        if self.rule == ORACLE:
            if success is None:
                raise ConfigError("the oracle help rule needs each dialog's true success")
            return asked & success
        helped = asked & (n_commands > 0)
        self.where[asked] = np.where(helped[asked], viewpoints[asked], -1)
        return helped

    def after_move(self, commanded: NDArray[np.bool_], before: NDArray[np.int64],
                   after: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:  # fmt: skip
        """The robots whose earlier dialog is now judged a failure (``executed``: a command
        they executed left their pose unchanged) and the viewpoints of those dialogs."""
        if self.rule != "executed":
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        judged = commanded & (before == after) & (self.where >= 0)
        rows = np.flatnonzero(judged)
        viewpoints = self.where[rows].copy()
        self.where[rows] = -1
        return rows, viewpoints

    def reset(self, mask: NDArray[np.bool_]) -> None:
        """New episodes where ``mask`` is set."""
        self.where[mask] = -1

    def state_dict(self, rows: NDArray[np.bool_]) -> dict[str, Any]:
        """Copies of ``rows``' state."""
        return {name: getattr(self, name)[rows].copy() for name in self._state_fields}

    def load_state_dict(self, rows: NDArray[np.bool_], state: dict[str, Any]) -> None:
        """Restore ``rows``' state (a checkpoint from before this state: nothing pending)."""
        self.where[rows] = np.asarray(state.get("where", np.full(int(rows.sum()), -1)))
