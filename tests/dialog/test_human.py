"""A person as the operator: their answers, and commands planned exactly as the simulated
operator plans them (docs/design.md §5), checked on the hand-worked door house."""

from __future__ import annotations

import pytest

from gvdn.dialog.acts import DialogAct, inform_object
from gvdn.dialog.human import ANSWER_ACTS, Answer, HumanOperator, answer_act
from gvdn.dialog.operator import Operator
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import DialogSession
from gvdn.errors import ConfigError
from gvdn.world.house import House
from gvdn.world.navigation import pose_index
from gvdn.world.task import make_target

KITCHEN, LIVING = 0, 1


def _op(house: House, vp: int = 1) -> HumanOperator:
    return HumanOperator(house, make_target(house, "clock"), pose_index(vp, 0, 1))


def test_the_true_room_gives_the_simulated_operators_commands(door_house: House) -> None:
    human, simulated = _op(door_house), _op(door_house)
    simulated = Operator(door_house, human.target, human.robot_pose)
    expected = simulated.reply(inform_object("sink"))  # only the kitchen holds a sink
    human.prepare(Answer(room=KITCHEN))
    assert human.reply(inform_object("sink")) == expected
    assert expected.inform_slots["commands"] == ("right", "right", "right")
    assert human.done and human.success


def test_a_wrong_room_misleads_as_the_simulated_operator_does(door_house: House) -> None:
    human = _op(door_house)
    simulated = Operator(door_house, human.target, human.robot_pose)
    expected = simulated.reply(inform_object("lamp"))  # seen through the door: living room
    human.prepare(Answer(room=LIVING))
    assert human.reply(DialogAct("greeting")) == expected  # whatever the robot said
    assert expected.inform_slots["commands"] == ("right", "right", "forward")
    assert human.done and not human.success and human.believed_room == LIVING


@pytest.mark.parametrize("name", ANSWER_ACTS)
def test_answer_acts(door_house: House, name: str) -> None:
    op = _op(door_house)
    op.prepare(Answer(act=name))
    reply = op.reply(inform_object("chair"))
    assert reply == answer_act(name) and op.done == (name == "closing")
    assert op.commands == [] and not op.success


def test_greeting_and_request_ask_what_the_robot_sees_like_the_simulator(door_house) -> None:
    sim = Operator(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1))
    assert answer_act("greeting") == sim.reply(DialogAct("greeting"))
    assert answer_act("request") == sim.reply(inform_object("chair"))  # two rooms hold chairs


def test_the_robots_closing_ends_the_dialog_after_the_answer(door_house: House) -> None:
    op = _op(door_house)
    op.prepare(Answer(act="welcome"))
    op.reply(DialogAct("closing"))
    assert op.done


def test_bad_answers_are_refused(door_house: House) -> None:
    with pytest.raises(ConfigError, match="either an act or a room"):
        Answer()
    with pytest.raises(ConfigError, match="either an act or a room"):
        Answer(act="request", room=1)
    with pytest.raises(ConfigError, match="room 7 does not exist"):
        _op(door_house).prepare(Answer(room=7))
    with pytest.raises(ConfigError, match="unknown operator act"):
        _op(door_house).prepare(Answer(act="inform"))


def test_a_session_with_a_person_keeps_state_turns_and_rewards(door_house: House) -> None:
    target = make_target(door_house, "clock")
    session = DialogSession(door_house, target, pose_index(1, 0, 1))
    op = HumanOperator(door_house, target, pose_index(1, 0, 1))
    session.operator = op
    policy = RuleDialogPolicy()
    for answer in (Answer(act="greeting"), Answer(act="request"), Answer(room=KITCHEN)):
        action = policy(session.observation(), session.info())
        op.prepare(answer)
        session.step(action)
    result = session.result()
    assert session.done and result.success and result.turns == 3
    assert result.total_reward == 40 - 3
    assert [a.act for s, a in result.transcript if s == "operator"] == [
        "greeting",
        "request",
        "inform",
    ]


def test_a_huge_room_number_is_not_echoed_whole(door_house) -> None:
    """Issue 46, row 16: a 4,000-digit room in a 400 answer is cut to its first digits."""
    with pytest.raises(ConfigError) as caught:
        _op(door_house).prepare(Answer(room=10**3999))
    message = str(caught.value)
    assert "(4000 digits) does not exist" in message and len(message) < 200
