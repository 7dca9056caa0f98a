"""Natural-language templates for every dialog act, robot and operator side.

The dialog runs at TC-Bot's semantic level; these templates only render it for people
(transcripts, `gvdn dialog`, `gvdn demo`). Every template is filled from the act's slots and
none leaves a placeholder behind (a test renders every act).
"""

from __future__ import annotations

from collections.abc import Sequence

from gvdn.dialog.acts import DialogAct

ROBOT_TEMPLATES: dict[str, str] = {
    "greeting": "Hello! I am lost, could you help me?",
    "request_next_act": "What should I do next?",
    "thanks": "Thank you!",
    "ok": "OK.",
    "not_clear": "Sorry, I did not understand that.",
    "closing": "Goodbye.",
    "you_just_said": "Could you say that again?",
    "inform": "I can see {object}.",
}
OPERATOR_TEMPLATES: dict[str, str] = {
    "greeting": "Hello! Which objects can you see around you?",
    "request": "Which objects can you see around you?",
    "inform": "I think you are {where}. {commands}",
    "inform_no_commands": "I think you are {where}, but I have no directions for you.",
    "not_clear": "Sorry, I can't tell where you are.",
    "welcome": "You're welcome.",
    "closing": "Goodbye, good luck!",
    "you_just_said": "I said: {repeated}",
}
_COUNTS = {1: "", 2: " twice", 3: " three times"}
_PHRASES = {
    "left": "turn left",
    "right": "turn right",
    "up": "look up",
    "down": "look down",
    "forward": "go forward",
}


_VOWEL_LETTERS = "aefhilmnorsx"
"""single letters whose spoken name starts with a vowel ("an L shape sofa")"""


def article(noun: str) -> str:
    """``a`` or ``an`` for a noun (``some`` for a plural such as ``weights``)."""
    words = noun.split() or [""]
    if words[-1].endswith("s") and not words[-1].endswith(("ss", "us", "is")):
        return "some"
    if len(words[0]) == 1:
        return "an" if words[0].lower() in _VOWEL_LETTERS else "a"
    return "an" if noun[:1].lower() in "aeiou" else "a"


def spoken_object(category: str) -> str:
    """A category as a phrase: ``a fireplace``, ``some weights``, ``a handrail in another room``
    (REVERIE marks objects annotated from another room with ``/otherroom``)."""
    noun, _, rest = category.partition("/")
    noun = noun.strip()
    if rest.replace(" ", "") == "otherroom":
        return f"{article(noun)} {noun} in another room"
    return f"{article(category)} {category}"


def spoken_room(label: str) -> str:
    """Where a room is: ``in the kitchen``, ``on the stairs``, ``in region 5`` (no label)."""
    if label.startswith("region "):
        return f"in {label}"
    if label == "stairs":
        return "on the stairs"
    return f"in the {label.replace('/', ' / ')}"


def describe_commands(commands: Sequence[str]) -> str:
    """``["left", "forward", "forward"]`` → ``Turn left, then go forward twice.``"""
    runs: list[tuple[str, int]] = []
    for c in commands:
        if runs and runs[-1][0] == c:
            runs[-1] = (c, runs[-1][1] + 1)
        else:
            runs.append((c, 1))
    parts = [_PHRASES.get(c, c) + _COUNTS.get(n, f" {n} times") for c, n in runs]
    if not parts:
        return ""
    text = parts[0] if len(parts) == 1 else ", then ".join(parts)
    return text[0].upper() + text[1:] + "."


def render(speaker: str, act: DialogAct) -> str:
    """One utterance, without the speaker's name."""
    if speaker == "robot":
        template = ROBOT_TEMPLATES[act.act]
        if act.act == "inform":
            obj = act.inform_slots.get("object")
            return template.format(object=spoken_object(str(obj)) if obj else "something")
        return template
    if act.act == "inform":
        where = spoken_room(str(act.inform_slots.get("room", "region ?")))
        commands = list(act.inform_slots.get("commands", ()))
        if not commands:
            return OPERATOR_TEMPLATES["inform_no_commands"].format(where=where)
        return OPERATOR_TEMPLATES["inform"].format(
            where=where, commands=describe_commands(commands)
        )
    if act.act == "you_just_said":
        repeated = render(
            "operator", DialogAct(_repeated_act(act), act.inform_slots, act.request_slots)
        )
        return OPERATOR_TEMPLATES["you_just_said"].format(repeated=repeated)
    return OPERATOR_TEMPLATES[act.act]


def _repeated_act(act: DialogAct) -> str:
    if "room" in act.inform_slots:
        return "inform"
    return "request" if act.request_slots else "not_clear"


def render_transcript(transcript: Sequence[tuple[str, DialogAct]]) -> str:
    """A transcript as lines ``Robot: ...`` / ``Operator: ...``."""
    return "\n".join(
        f"{speaker.capitalize()}: {render(speaker, act)}" for speaker, act in transcript
    )
