"""The six methods of the paper (§3.2; docs/design.md §6), and our extensions of them.

An extension is named after its base method: ``gvdn-a+memory`` is GVDN-A with the dialog
memory in the central state (`gvdn.agents.memory`). Extensions are ours, not the paper's:
they carry their own names and the paper's six keep the paper's definition (docs/agents.md, "Our extensions").
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

from gvdn.errors import ConfigError


@dataclass(frozen=True)
class MethodSpec:
    """Which central learner a method uses, and how it talks to the operator."""

    name: str
    central: str
    """``dqn`` or ``a2c``"""
    dialog: str
    """``none``, ``rule`` (RBD trigger + script) or ``learned`` (dialog activation + dialog DQN)"""
    label: str
    """the paper's name (with its extensions: ``GVDN-A+memory``)"""
    memory: bool = False
    """the central agent sees the dialog memory (`gvdn.agents.memory`; ours)"""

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


EXTENSIONS: dict[str, str] = {
    "memory": "the dialog memory in the central agent's state (gvdn.agents.memory)",
}
"""our extensions of the paper's methods, by the suffix that names them (``<method>+<ext>``)"""


def method_spec(name: str) -> MethodSpec:
    """A method by name: one of the paper's six, or one with our extensions
    (``gvdn-a+memory``); an unknown name is an error listing the methods and extensions."""
    base, *extensions = name.split("+")
    if base not in METHODS or not all(e in EXTENSIONS for e in extensions) or len(set(extensions)) != len(extensions):
        raise ConfigError(f"unknown method {name!r}: use {', '.join(METHODS)}, optionally with "
                          f"{' '.join('+' + e for e in EXTENSIONS)} (e.g. gvdn-a+memory)")  # fmt: skip
    spec = METHODS[base]
    if not extensions:
        return spec
    label = spec.label + "".join(f"+{e}" for e in extensions)
    return replace(spec, name=name, label=label, memory="memory" in extensions)


def is_method(name: str) -> bool:
    """Whether ``name`` is a method (`method_spec` accepts it)."""
    try:
        method_spec(name)
    except ConfigError:
        return False
    return True


def method_order(names: Iterable[object]) -> list[str]:
    """The methods among ``names``: the paper's order, each base method followed by its
    extensions (sorted)."""
    present = {n for n in names if isinstance(n, str) and is_method(n)}
    return [m for base in METHODS for m in sorted(present) if m.split("+")[0] == base]
