"""Dialog acts as TC-Bot-style semantic frames, and the robot's feasible actions.

A frame is ``{act, slots}``; `DialogAct.as_frame` gives TC-Bot's spelling
(``{"diaact": ..., "inform_slots": {...}, "request_slots": {...}}``). The robot's feasible
actions are the paper's eight acts: every act without a slot, plus one ``inform(object=c)``
per category ``c`` of the house vocabulary (the paper's vocabulary gives 42 actions; ours
depends on the house).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

ROBOT_ACTS: tuple[str, ...] = (
    "greeting",
    "request_next_act",
    "thanks",
    "ok",
    "not_clear",
    "closing",
    "you_just_said",
    "inform",
)
"""the paper's eight robot dialog acts (A.2)"""
SLOTLESS_ROBOT_ACTS: tuple[str, ...] = ROBOT_ACTS[:-1]

OPERATOR_ACTS: tuple[str, ...] = (
    "greeting",
    "request",
    "inform",
    "not_clear",
    "welcome",
    "closing",
    "you_just_said",
)
"""acts of the simulated operator (docs/dialog.md has the rule behind each)"""
SLOTS: tuple[str, ...] = ("object", "room", "commands")
"""slot names that occur in frames of either side"""


@dataclass(frozen=True)
class DialogAct:
    """One dialog act: an act name with inform slots (values) and request slots (asked for)."""

    act: str
    inform_slots: Mapping[str, Any] = field(default_factory=dict)
    request_slots: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The act as a short string: ``inform(fireplace)``, ``greeting``, ``request(object)``."""
        if self.act == "inform" and "object" in self.inform_slots:
            return f"inform({self.inform_slots['object']})"
        if self.request_slots:
            return f"{self.act}({','.join(self.request_slots)})"
        return self.act

    def as_frame(self) -> dict[str, Any]:
        """TC-Bot's frame: ``diaact``, ``inform_slots``, ``request_slots``."""
        return {
            "diaact": self.act,
            "inform_slots": dict(self.inform_slots),
            "request_slots": {slot: "UNK" for slot in self.request_slots},
        }


def inform_object(category: str) -> DialogAct:
    """The robot's ``inform(object=category)``."""
    return DialogAct("inform", {"object": category})


def robot_actions(vocabulary: Sequence[str]) -> tuple[DialogAct, ...]:
    """The robot's feasible dialog actions: the slotless acts, then one inform per category."""
    return tuple(DialogAct(a) for a in SLOTLESS_ROBOT_ACTS) + tuple(
        inform_object(c) for c in vocabulary
    )


def action_names(vocabulary: Sequence[str]) -> tuple[str, ...]:
    """Names of the feasible actions (``"greeting"``, ..., ``"inform(fireplace)"``)."""
    return tuple(a.name for a in robot_actions(vocabulary))


def house_actions(house: Any, vocabulary: Sequence[str]) -> tuple[tuple[DialogAct, ...], tuple[str, ...]]:
    """The feasible actions over a house's dialog vocabulary and their names, cached on the house."""
    key = ("dialog_actions", tuple(vocabulary))
    if key not in house.cache:
        acts = robot_actions(vocabulary)
        house.cache[key] = (acts, tuple(a.name for a in acts))
    return house.cache[key]
