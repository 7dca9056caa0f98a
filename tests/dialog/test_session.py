"""Dialog sessions: TC-Bot's rewards, the 20-turn limit, recorded turns and the state vector."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from gvdn.dialog import (
    DialogRewards,
    DialogSession,
    DialogState,
    OperatorConfig,
    Turn,
    action_names,
    robot_actions,
    run_dialog,
    state_dim,
)
from gvdn.dialog.acts import OPERATOR_ACTS, ROBOT_ACTS, SLOTS
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import House
from gvdn.world.navigation import pose_index
from gvdn.world.task import make_target


def scripted(*acts: str):
    """A policy that says ``acts`` in order, then ``ok`` forever."""

    def policy(state: np.ndarray, info: dict[str, Any]) -> int:
        turn = info["turn"]
        return info["action_names"].index(acts[turn] if turn < len(acts) else "ok")

    return policy


def test_feasible_actions_per_house(house_i: House, house_ii: House) -> None:
    assert len(robot_actions(dialog_vocabulary(house_i))) == 7 + 36 == 43  # house-I's 37 labels less 'handrail /otherroom'
    assert len(action_names(dialog_vocabulary(house_ii))) == 7 + 37 == 44  # house-II's 38 labels less 'floor/other room'
    names = action_names(dialog_vocabulary(house_i))
    assert names[:7] == (
        "greeting",
        "request_next_act",
        "thanks",
        "ok",
        "not_clear",
        "closing",
        "you_just_said",
    )
    assert "inform(fireplace)" in names and len(set(names)) == len(names)
    assert robot_actions(dialog_vocabulary(house_i))[names.index("inform(fireplace)")].as_frame() == {
        "diaact": "inform",
        "inform_slots": {"object": "fireplace"},
        "request_slots": {},
    }


def test_state_dims(house_i: House, house_ii: House) -> None:
    assert state_dim(len(dialog_vocabulary(house_i))) == 7 + 3 + 8 + 2 * 36 + 20 == 110
    assert state_dim(len(dialog_vocabulary(house_ii))) == 112


def test_successful_dialog_rewards(door_house: House) -> None:
    result = run_dialog(
        door_house, make_target(door_house, "clock"), pose_index(1, 0, 1), scripted("inform(sink)")
    )
    assert result.success and result.turns == 1
    assert result.total_reward == 40 - 1
    assert result.commands == ("right", "right", "right")
    assert result.believed_room == result.true_room == 0


def test_misleading_dialog_rewards(door_house: House) -> None:
    result = run_dialog(
        door_house,
        make_target(door_house, "clock"),
        pose_index(1, 0, 1),
        scripted("greeting", "inform(lamp)"),
    )
    assert not result.success and result.turns == 2
    assert result.total_reward == -20 - 2
    assert result.commands == ("right", "right", "forward")  # misleading ones are kept
    assert (result.believed_room, result.true_room) == (1, 0)


def test_twenty_turns_end_the_dialog_with_minus_twenty_minus_turns(door_house: House) -> None:
    record: list[Turn] = []
    result = run_dialog(
        door_house, make_target(door_house, "clock"), pose_index(1, 0, 1), scripted(), record=record
    )
    assert result.turns == 20 and not result.success
    assert result.total_reward == -20 - 20
    assert [t.reward for t in record] == [-1.0] * 19 + [-21.0]
    assert [t.done for t in record] == [False] * 19 + [True]
    assert result.candidate_rooms == (0, 1)


def test_closing_ends_the_dialog_as_a_failure(door_house: House) -> None:
    result = run_dialog(door_house, make_target(door_house, "clock"), 0, scripted("closing"))
    assert (result.turns, result.success, result.total_reward) == (1, False, -21.0)


def test_recorded_turns_chain_states(door_house: House) -> None:
    record: list[Turn] = []
    run_dialog(
        door_house,
        make_target(door_house, "clock"),
        pose_index(0, 0, 1),
        scripted("greeting", "inform(chair)", "inform(sink)"),
        record=record,
    )
    assert len(record) == 3
    names = action_names(dialog_vocabulary(door_house))
    assert [names[t.action] for t in record] == ["greeting", "inform(chair)", "inform(sink)"]
    for a, b in itertools.pairwise(record):
        np.testing.assert_array_equal(a.next_state, b.state)
    assert record[-1].reward == 39.0 and record[-1].done


def test_custom_rewards_and_turn_limit(door_house: House) -> None:
    cfg = OperatorConfig(max_turns=5)
    rewards = DialogRewards(success=10.0, failure=-5.0, per_turn=-0.5)
    result = run_dialog(
        door_house, make_target(door_house, "clock"), 0, scripted(), config=cfg, rewards=rewards
    )
    assert result.turns == 5 and result.total_reward == -5.0 - 2.5
    session = DialogSession(door_house, make_target(door_house, "clock"), 0, cfg, rewards)
    assert session.observation().shape == (state_dim(len(dialog_vocabulary(door_house)), 5),)


def test_step_after_the_end_raises(door_house: House) -> None:
    session = DialogSession(door_house, make_target(door_house, "clock"), 0)
    session.step(session.action_names.index("closing"))
    with pytest.raises(RuntimeError):
        session.step(0)


def test_state_vector_layout(door_house: House) -> None:
    vocab = dialog_vocabulary(door_house)
    assert vocab == ("chair", "clock", "lamp", "sink")
    n_op, n_slots, n_robot, n_cat = len(OPERATOR_ACTS), len(SLOTS), len(ROBOT_ACTS), len(vocab)
    robot = n_op + n_slots
    informed = robot + n_robot
    objs = informed + n_cat
    turn = objs + n_cat
    seen = DialogSession(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1))
    assert seen.observation()[objs:turn].tolist() == [1.0, 1.0, 1.0, 1.0]  # + the far clock
    session = DialogSession(
        door_house, make_target(door_house, "clock"), pose_index(1, 0, 1), perception="annotated"
    )
    v = session.observation()
    assert v.shape == (turn + 20,) and v.dtype == np.float32
    assert v[:objs].sum() == 0  # nothing said yet
    assert v[objs:turn].tolist() == [1.0, 0.0, 1.0, 1.0]  # vp1's boxes: chair, lamp, sink
    assert v[turn] == 1.0 and v[turn + 1 :].sum() == 0
    session.step(session.action_names.index("inform(chair)"))
    v = session.observation()
    assert np.flatnonzero(v[:n_op]).tolist() == [OPERATOR_ACTS.index("request")]
    assert np.flatnonzero(v[n_op:robot]).tolist() == [SLOTS.index("object")]
    assert np.flatnonzero(v[robot:informed]).tolist() == [ROBOT_ACTS.index("inform")]
    assert v[informed:objs].tolist() == [1.0, 0.0, 0.0, 0.0]
    assert np.flatnonzero(v[turn:]).tolist() == [1]
    session.step(session.action_names.index("greeting"))
    v = session.observation()
    assert v[informed:objs].tolist() == [1.0, 0.0, 0.0, 0.0]  # informed so far stays
    assert np.flatnonzero(v[robot:informed]).tolist() == [ROBOT_ACTS.index("greeting")]
    assert np.flatnonzero(v[turn:]).tolist() == [2]
    session.step(session.action_names.index("inform(sink)"))
    v = session.observation()
    assert np.flatnonzero(v[:n_op]).tolist() == [OPERATOR_ACTS.index("inform")]
    assert np.flatnonzero(v[n_op:robot]).tolist() == [SLOTS.index("room"), SLOTS.index("commands")]
    assert v[informed:objs].tolist() == [1.0, 0.0, 0.0, 1.0]


def test_objs_of_the_state_are_every_view_of_the_viewpoint(house_i: House) -> None:
    """Annotated perception: Objs are the categories REVERIE annotates at the viewpoint."""
    from gvdn.dialog import visible_categories

    for v, vp in enumerate(house_i.viewpoints):
        expected = {house_i.objects[i].category for i in house_i.objects_visible[vp.id]} - {None}
        expected &= set(dialog_vocabulary(house_i))  # a label a person cannot place is not said
        for view in (0, 17, 35):
            state = DialogState(house_i, v * 36 + view, "annotated")
            assert set(state.visible) == expected
        cats = visible_categories(house_i, v, "annotated")
        areas = [
            max(
                house_i.objects[i].views[vp.id].largest_area()
                for i in house_i.objects_visible[vp.id]
                if house_i.objects[i].category == c
            )
            for c in cats
        ]
        assert areas == sorted(areas, reverse=True)  # largest box first
