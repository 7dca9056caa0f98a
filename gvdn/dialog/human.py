"""A person as the operator (docs/design.md §10): their answers are given from outside, one per robot act.

`HumanOperator` is an `Operator` whose `reply` returns the answer the person chose, so that a
`DialogSession` (state vector, transcript, turn limit, rewards) runs exactly as with the
simulated operator. The person answers with one of `ANSWER_ACTS` or by choosing a room; a room
ends the dialog with commands planned exactly as the simulated operator plans them (§5): from
the robot's true pose if it is the robot's room, else from the chosen room's representative
pose — so a wrong room gives misleading commands.

Rules that differ from the simulated operator because a person decides:

* the person's answer may be any of the acts or a room, whatever the robot said;
* ``closing`` from the person ends the dialog without commands (a failed dialog);
* after the robot's ``closing`` the dialog ends with the person's answer, whichever it is (a room
  still gives commands: the person's last word).
"""

from __future__ import annotations

from dataclasses import dataclass

from gvdn.dialog.acts import DialogAct
from gvdn.dialog.operator import Operator
from gvdn.errors import ConfigError

ANSWER_ACTS: tuple[str, ...] = ("request", "not_clear", "greeting", "welcome", "closing")
"""the acts a person can answer with (besides choosing a room)"""


def answer_act(name: str) -> DialogAct:
    """The frame of a person's answer act; ``greeting`` and ``request`` ask what the robot sees,
    as the simulated operator's do (so the dialog state looks the same to a learned policy)."""
    if name not in ANSWER_ACTS:
        raise ConfigError(f"unknown operator act {name!r}: use one of {', '.join(ANSWER_ACTS)}")
    if name in ("greeting", "request"):
        return DialogAct(name, request_slots=("object",))
    return DialogAct(name)


@dataclass(frozen=True)
class Answer:
    """What the person chose: an act of `ANSWER_ACTS`, or a room (Matterport region id)."""

    act: str | None = None
    room: int | None = None

    def __post_init__(self) -> None:
        if (self.act is None) == (self.room is None):
            raise ConfigError("an answer is either an act or a room")

    @property
    def key(self) -> str | int:
        """The act name or the room id (how logs and replays compare answers)."""
        if self.act is not None:
            return self.act
        assert self.room is not None  # __post_init__: an act or a room
        return self.room


class HumanOperator(Operator):
    """An operator whose answers come from a person: `prepare` one, then `reply` returns it."""

    pending: Answer | None = None

    def prepare(self, answer: Answer) -> None:
        """The person's answer to the robot act about to be played."""
        if answer.room is not None and not 0 <= answer.room < len(self.house.rooms):
            raise ConfigError(
                f"room {_shown(answer.room)} does not exist in {self.house.name} "
                f"(rooms 0..{len(self.house.rooms) - 1})"
            )
        if answer.act is not None:
            answer_act(answer.act)  # validates the name
        self.pending = answer

    def _answer(self, act: DialogAct) -> DialogAct:
        answer, self.pending = self.pending, None
        if answer is None:
            raise RuntimeError("HumanOperator.reply called before prepare")
        if answer.room is not None:
            return self._give_commands(answer.room)
        if answer.act == "closing" or act.act == "closing":
            self.done = True
        return answer_act(str(answer.act))


def _shown(number: int, limit: int = 20) -> str:
    """A client's number in an error, cut to ``limit`` digits (a 4,000-digit room is not echoed)."""
    text = str(number)
    return text if len(text) <= limit else f"{text[: limit - 1]}… ({len(text)} digits)"
