"""Natural-language templates: every act of both sides renders, with no placeholder left."""

from __future__ import annotations

import re

import numpy as np
import pytest

from gvdn.dialog import DialogAct, DialogSession, render, render_transcript, robot_actions
from gvdn.dialog.acts import OPERATOR_ACTS, ROBOT_ACTS
from gvdn.dialog.nlg import (
    OPERATOR_TEMPLATES,
    ROBOT_TEMPLATES,
    describe_commands,
    spoken_object,
    spoken_room,
)
from gvdn.world.house import House
from gvdn.world.task import choose_targets
from gvdn.dialog.vocabulary import dialog_vocabulary

LEFTOVER = re.compile(r"[{}]|\bNone\b|\(\)")


def assert_clean(text: str) -> None:
    assert text and not LEFTOVER.search(text), text
    assert text[-1] in ".!?", text
    assert "  " not in text and text == text.strip(), text


def operator_acts_of(house: House) -> list[DialogAct]:
    """Every operator act a house's dialogs can produce: each room named with and without
    commands, and each repeat."""
    request = DialogAct("request", request_slots=("object",))
    acts = [
        DialogAct("greeting", request_slots=("object",)),
        request,
        DialogAct("not_clear"),
        DialogAct("welcome"),
        DialogAct("closing"),
        DialogAct("you_just_said", request_slots=("object",)),
        DialogAct("you_just_said"),
    ]
    for room in house.rooms:
        for commands in ((), ("left",), ("forward", "forward", "up"), ("down", "right", "right")):
            inform = DialogAct("inform", {"room": room.name, "commands": commands})
            acts += [inform, DialogAct("you_just_said", inform.inform_slots)]
    return acts


def test_every_act_has_a_template() -> None:
    assert set(ROBOT_ACTS) <= set(ROBOT_TEMPLATES)
    assert set(OPERATOR_ACTS) <= set(OPERATOR_TEMPLATES)


@pytest.mark.parametrize("which", ["house_i", "house_ii", "small_house", "door_house"])
def test_every_robot_action_renders(which: str, request: pytest.FixtureRequest) -> None:
    house: House = request.getfixturevalue(which)
    texts = [render("robot", act) for act in robot_actions(dialog_vocabulary(house))]
    for text in texts:
        assert_clean(text)
    assert len(set(texts)) == len(texts)  # every action says something different


@pytest.mark.parametrize("which", ["house_i", "house_ii", "small_house", "door_house"])
def test_every_operator_act_renders(which: str, request: pytest.FixtureRequest) -> None:
    house: House = request.getfixturevalue(which)
    for act in operator_acts_of(house):
        assert_clean(render("operator", act))


def test_operator_acts_met_in_real_dialogs_render(real_house: House) -> None:
    rng = np.random.default_rng(0)
    target = choose_targets(real_house)[0]
    seen: set[str] = set()
    for start in rng.choice(target.start_poses, size=60):
        session = DialogSession(real_house, target, int(start))
        while not session.done:
            session.step(int(rng.integers(len(session.actions))))
        for speaker, act in session.transcript:
            assert_clean(render(speaker, act))
            seen.add(f"{speaker}:{act.act}")
        for line in render_transcript(session.transcript).splitlines():
            assert re.fullmatch(r"(Robot|Operator): \S.*", line)
    assert {"operator:inform", "operator:request", "operator:not_clear"} <= seen


def test_examples_read_as_documented() -> None:
    assert render("robot", DialogAct("inform", {"object": "fireplace"})) == "I can see a fireplace."
    assert render("robot", DialogAct("inform", {"object": "armchair"})) == "I can see an armchair."
    assert render("robot", DialogAct("inform", {"object": "weights"})) == "I can see some weights."
    assert spoken_object("handrail /otherroom") == "a handrail in another room"
    assert spoken_room("stairs") == "on the stairs" and spoken_room("region 5") == "in region 5"
    assert describe_commands(["left", "forward", "forward"]) == "Turn left, then go forward twice."
    assert describe_commands(["right", "right", "right"]) == "Turn right three times."
    assert describe_commands(["up", "down", "up"]) == "Look up, then look down, then look up."
    assert describe_commands([]) == ""
    act = DialogAct("inform", {"room": "kitchen", "commands": ("left", "left", "forward")})
    assert (
        render("operator", act)
        == "I think you are in the kitchen. Turn left twice, then go forward."
    )
    no_way = DialogAct("inform", {"room": "lounge", "commands": ()})
    assert (
        render("operator", no_way)
        == "I think you are in the lounge, but I have no directions for you."
    )
    repeat = DialogAct("you_just_said", act.inform_slots)
    assert render("operator", repeat) == "I said: " + render("operator", act)
    transcript = [
        ("robot", DialogAct("greeting")),
        ("operator", DialogAct("greeting", request_slots=("object",))),
    ]
    assert render_transcript(transcript) == (
        "Robot: Hello! I am lost, could you help me?\n"
        "Operator: Hello! Which objects can you see around you?"
    )
