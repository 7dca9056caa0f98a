"""The central agent's rewards (paper §3, A.1; docs/design.md §3), all configurable."""

from __future__ import annotations

from dataclasses import dataclass

from gvdn.errors import check_ranges


@dataclass(frozen=True)
class NavigationRewards:
    """Rewards of `gvdn/Navigation-v0`.

    Reward-hacking risk: the dialog rewards are positive (the paper wants a successful dialog to
    earn four times an unsuccessful one, A.1), so a policy that keeps asking collects reward
    while taking more steps. The truncation penalty and the time limit bound it; the training
    loop measures dialogs per episode so that the effect is visible, not hidden.
    """

    success: float = 10.0
    """on reaching a target pose ("it will receive reward 10", §3)"""
    failure: float = -5.0
    """when the episode ends without success ("otherwise -5", §3)"""
    step: float = -0.01
    """r_nav, per locomotive step ("a small time penalty", A.1; our value)"""
    dialog_ok: float = 0.2
    """r_dialog_ok, a dialog activation whose dialog succeeded (A.1: 4 × r_dialog_fail;
    our value)"""
    dialog_fail: float = 0.05
    """r_dialog_fail, a dialog activation whose dialog failed (our value)"""

    def __post_init__(self) -> None:
        check_ranges(self, success="finite", failure="finite", step="finite",
                     dialog_ok="finite", dialog_fail="finite")  # fmt: skip
