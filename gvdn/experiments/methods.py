"""The six methods of the paper (§3.2; docs/design.md §6)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MethodSpec:
    """Which central learner a method uses, and how it talks to the operator."""

    name: str
    central: str
    """``dqn`` or ``a2c``"""
    dialog: str
    """``none``, ``rule`` (RBD trigger + script) or ``learned`` (dialog activation + dialog DQN)"""
    label: str
    """the paper's name"""

    @property
    def n_actions(self) -> int:
        """Central actions: 5 locomotive, plus the dialog activation for learned dialog."""
        return 6 if self.dialog == "learned" else 5


METHODS: dict[str, MethodSpec] = {
    m.name: m
    for m in (
        MethodSpec("nav-dqn", "dqn", "none", "Nav-DQN"),
        MethodSpec("nav-a2c", "a2c", "none", "Nav-A2C"),
        MethodSpec("nav-rbd-dqn", "dqn", "rule", "Nav-RBD-DQN"),
        MethodSpec("nav-rbd-a2c", "a2c", "rule", "Nav-RBD-A2C"),
        MethodSpec("gvdn-d", "dqn", "learned", "GVDN-D"),
        MethodSpec("gvdn-a", "a2c", "learned", "GVDN-A"),
    )
}
