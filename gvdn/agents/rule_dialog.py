"""The RBD script as a dialog agent of the training loop (it learns nothing).

It says what `gvdn.dialog.rule_policy.RuleDialogPolicy` says, read from the per-viewpoint
script table `rule_scripts` builds from that same policy: the act of a dialog's turn ``t`` at
viewpoint ``v`` is ``table[v, t]``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import LearnsNothing
from gvdn.dialog.rule_policy import RuleDialogPolicy, rule_scripts
from gvdn.dialog.state import visible_categories
from gvdn.world.house import House
from gvdn.world.perception import Perception


class RuleDialogAgent(LearnsNothing):
    """The rule-based dialog for every seed of a group (seeds do not change a script)."""

    def __init__(
        self,
        houses: House | list[House],
        n_seeds: int,
        policy: RuleDialogPolicy | None = None,
        visible: Callable[[House, int], list[str]] | None = None,
        vocabulary: tuple[str, ...] | None = None,
        perception: str | Perception | None = None,
    ) -> None:
        self.n_seeds = n_seeds
        self.policy = policy or RuleDialogPolicy()
        see = visible or (lambda h, v: visible_categories(h, v, perception))
        self.table, self.lengths = rule_scripts(houses, self.policy, see, vocabulary)

    def act(
        self,
        obs: NDArray[np.float32],
        seeds: NDArray[np.int64],
        explore: bool,
        progress: float,
        context: dict[str, Any] | None = None,
    ) -> NDArray[np.int64]:
        """The script's act for each dialog's viewpoint and turn (``context`` from the batch)."""
        if context is None:
            raise ValueError("the rule-based dialog needs each dialog's viewpoint and turn")
        v, turn = context["viewpoints"], context["turns"]
        return self.table[v, np.minimum(turn, self.lengths[v] - 1)]

    def state_dict(self) -> list[dict[str, Any]]:
        """No state."""
        return [{} for _ in range(self.n_seeds)]

    def load_state_dict(self, states: list[dict[str, Any]]) -> None:
        """No state."""
