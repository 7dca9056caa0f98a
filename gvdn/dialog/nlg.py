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
    "inform": "I can see {article} {object}.",
}
OPERATOR_TEMPLATES: dict[str, str] = {
    "greeting": "Hello! Tell me what you can see.",
    "request": "What else can you see?",
    "inform": "I think you are in the {room}. {commands}",
    "inform_no_commands": "I think you are in the {room}, but I have no directions for you.",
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


def article(noun: str) -> str:
    """``a`` or ``an`` for a noun."""
    return "an" if noun[:1].lower() in "aeiou" else "a"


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
            obj = str(act.inform_slots.get("object", "something"))
            return template.format(article=article(obj), object=obj)
        return template
    if act.act == "inform":
        room = str(act.inform_slots.get("room", "somewhere"))
        commands = list(act.inform_slots.get("commands", ()))
        if not commands:
            return OPERATOR_TEMPLATES["inform_no_commands"].format(room=room)
        return OPERATOR_TEMPLATES["inform"].format(room=room, commands=describe_commands(commands))
    if act.act == "you_just_said":
        repeated = render("operator", DialogAct(_repeated_act(act), act.inform_slots, act.request_slots))
        return OPERATOR_TEMPLATES["you_just_said"].format(repeated=repeated)
    return OPERATOR_TEMPLATES[act.act]


def _repeated_act(act: DialogAct) -> str:
    if "room" in act.inform_slots:
        return "inform"
    return "request" if act.request_slots else "not_clear"


def render_transcript(transcript: Sequence[tuple[str, DialogAct]]) -> str:
    """A transcript as lines ``Robot: ...`` / ``Operator: ...``."""
    return "\n".join(f"{speaker.capitalize()}: {render(speaker, act)}" for speaker, act in transcript)
