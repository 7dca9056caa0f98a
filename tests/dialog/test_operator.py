"""The simulated operator against hand-worked cases (paper A.2, docs/design.md §5).

The procedural cases use ``door_house`` (tests/conftest.py), whose geometry makes every
expected answer derivable by hand (its annotated boxes: ``annotated`` perception); the house-I
cases pick their examples from the map.
"""

from __future__ import annotations

import pytest

from gvdn.dialog.acts import DialogAct, inform_object
from gvdn.dialog.operator import Operator, OperatorConfig, representative_pose, room_masks
from gvdn.dialog.state import visible_categories
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES, pose_index
from gvdn.world.task import choose_targets, make_target


def names(actions: list[int]) -> list[str]:
    return [MOVE_NAMES[a] for a in actions]


# -- the door house, by hand ---------------------------------------------------------------


def test_door_house_is_what_the_cases_assume(door_house: House) -> None:
    by_category = {o.category: o for o in door_house.objects if o.category != "chair"}
    assert by_category["lamp"].region == 1  # largest from vp2, in the living room
    assert "door-test-vp001" in by_category["lamp"].views  # ... yet seen from the kitchen
    assert by_category["sink"].region == 0
    assert visible_categories(door_house, 1, "annotated") == ["chair", "lamp", "sink"]
    # line of sight adds the clock at the living room's far wall, 5.5 m away and smallest
    assert visible_categories(door_house, 1, "line-of-sight") == ["chair", "lamp", "sink", "clock"]
    assert room_masks(door_house) == {"chair": 0b11, "lamp": 0b10, "sink": 0b01, "clock": 0b10}
    # the living room's viewpoint nearest its centroid (6.5, 2.0) is vp4
    assert representative_pose(door_house, 1) == pose_index(4, 0, 1)
    assert representative_pose(door_house, 0) in (pose_index(0, 0, 1), pose_index(1, 0, 1))


def test_object_unique_to_the_robots_room_gives_correct_commands_in_one_turn(
    door_house: House,
) -> None:
    # robot in the kitchen at vp1 facing +y; the clock is faced from vp2 at heading 3 (+x):
    # turn right three times (to heading 3), then forward — the operator says the first 3
    op = Operator(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1))
    answer = op.reply(inform_object("sink"))
    assert answer == DialogAct(
        "inform", {"room": "kitchen", "commands": ("right", "right", "right")}
    )
    assert op.done and op.success
    assert op.believed_room == op.true_room == 0


def test_object_seen_through_a_door_misleads(door_house: House) -> None:
    # from the kitchen the robot sees the lamp, whose room is the living room: the operator
    # settles on the living room and plans from its representative pose vp4 facing +y:
    # right twice (heading 60°: vp3 lies 33.7° right of +y, vp2 out of view), forward to vp3,
    # then right to face the clock — first three: right, right, forward
    target = make_target(door_house, "clock")
    op = Operator(door_house, target, pose_index(1, 0, 1))
    assert "lamp" in visible_categories(door_house, 1, "annotated")
    answer = op.reply(inform_object("lamp"))
    assert answer.inform_slots == {"room": "living room", "commands": ("right", "right", "forward")}
    assert op.believed_room == 1 and op.true_room == 0
    assert op.done and not op.success
    assert op.commands != ["right", "right", "right"]  # what the robot really needed


def test_ambiguous_object_narrows_nothing_then_a_unique_one_decides(door_house: House) -> None:
    op = Operator(door_house, make_target(door_house, "clock"), pose_index(0, 0, 1))
    assert op.reply(inform_object("chair")) == DialogAct("request", request_slots=("object",))
    assert op.candidate_rooms == [0, 1] and op.believed_room is None and not op.done
    assert op.reply(inform_object("sink")).inform_slots["room"] == "kitchen"
    # from vp0 facing +y: right ×3, forward, forward; first three
    assert op.commands == ["right", "right", "right"] and op.success


def test_object_absent_everywhere_empties_the_candidates_for_good(door_house: House) -> None:
    op = Operator(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1))
    assert op.reply(inform_object("chair")).act == "request"
    assert op.reply(inform_object("bed")) == DialogAct("not_clear")  # no room holds a bed
    for category in ("sink", "chair", "lamp", "clock"):
        assert op.reply(inform_object(category)) == DialogAct("not_clear")
    assert op.candidates == 0 and op.believed_room is None and not op.done


def test_request_next_act_and_ok_ask_for_more_while_several_rooms_are_left(
    door_house: House,
) -> None:
    op = Operator(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1))
    for act in ("request_next_act", "ok"):
        assert op.reply(DialogAct(act)) == DialogAct("request", request_slots=("object",))
    assert not op.done


def test_slotless_acts_are_answered_by_the_documented_rules(door_house: House) -> None:
    op = Operator(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1))
    greeting = op.reply(DialogAct("greeting"))
    assert greeting == DialogAct("greeting", request_slots=("object",))
    assert op.reply(DialogAct("not_clear")) == greeting  # says it again
    assert op.reply(DialogAct("you_just_said")) == DialogAct(
        "you_just_said", request_slots=("object",)
    )
    assert op.reply(DialogAct("thanks")) == DialogAct("welcome")
    assert not op.done
    assert op.reply(DialogAct("closing")) == DialogAct("closing")
    assert op.done and not op.success and op.commands == []
    with pytest.raises(RuntimeError):
        op.reply(DialogAct("greeting"))


def test_max_commands_is_configurable(door_house: House) -> None:
    cfg = OperatorConfig(max_commands=5)
    op = Operator(door_house, make_target(door_house, "clock"), pose_index(0, 0, 1), cfg)
    op.reply(inform_object("sink"))
    assert op.commands == ["right", "right", "right", "forward", "forward"]


def test_one_room_house_gives_commands_on_request_next_act(door_house: House) -> None:
    from gvdn.world.procedural import PlacedObject, build_house

    house = build_house(
        "one-room",
        [(1.0, 1.0, 1.5), (3.0, 1.0, 1.5)],
        [0, 0],
        [(0, 1)],
        ["office"],
        [PlacedObject("desk", 0, (4.0, 1.0, 1.0), 0.4)],
    )
    op = Operator(house, make_target(house, "desk"), pose_index(0, 0, 1))
    answer = op.reply(DialogAct("request_next_act"))
    assert answer.act == "inform" and op.success and op.commands[0] == "right"


def test_robot_at_a_target_pose_gets_no_commands_and_fails(door_house: House) -> None:
    target = make_target(door_house, "clock")
    op = Operator(door_house, target, int(target.poses[0]))
    answer = op.reply(inform_object("clock"))
    assert op.believed_room == op.true_room == 1
    assert answer.inform_slots["commands"] == () and op.done and not op.success


# -- house-I -------------------------------------------------------------------------------


def test_house_i_unique_visible_object_gives_shortest_path_commands(
    house_i: House, bfs_path
) -> None:
    target = make_target(house_i, "fireplace")
    masks = room_masks(house_i)
    cases = 0
    for v, vp in enumerate(house_i.viewpoints):
        for c in visible_categories(house_i, v, "line-of-sight"):
            if masks[c] != 1 << vp.region:
                continue
            pose = pose_index(v, 0, 1)
            op = Operator(house_i, target, pose)
            answer = op.reply(inform_object(c))
            assert op.done and op.believed_room == vp.region
            assert op.commands == names(bfs_path(house_i, target, pose))
            assert op.success == bool(op.commands)
            assert answer.inform_slots["room"] == house_i.rooms[vp.region].name
            cases += 1
    assert cases >= 15


def test_house_i_pinned_example(house_i: House) -> None:
    # viewpoint c9e8dc09… lies in the lounge (region 4) and sees an armchair, which only the
    # lounge holds; facing 90°, the fireplace is three right turns and more away
    v = house_i.viewpoint_index["c9e8dc09263e4d0da77d16de0ecddd39"]
    assert house_i.viewpoints[v].region == 4 and room_masks(house_i)["armchair"] == 1 << 4
    op = Operator(house_i, make_target(house_i, "fireplace"), pose_index(v, 3, 1))
    op.reply(inform_object("armchair"))
    assert (op.believed_room, op.commands, op.success) == (4, ["right", "right", "right"], True)


def test_house_i_informing_an_unseen_object_of_another_room_misleads(
    house_i: House, bfs_path
) -> None:
    target = choose_targets(house_i)[0]
    masks = room_masks(house_i)
    cases = 0
    for v, vp in enumerate(house_i.viewpoints):
        seen = set(visible_categories(house_i, v, "annotated"))
        for c in house_i.vocabulary:
            room = masks[c].bit_length() - 1
            if c in seen or masks[c] != 1 << room or room == vp.region:
                continue
            op = Operator(house_i, target, pose_index(v, 0, 1))
            op.reply(inform_object(c))
            assert op.believed_room == room != op.true_room
            assert not op.success and op.done
            expected = bfs_path(house_i, target, representative_pose(house_i, room))
            assert op.commands == names(expected)
            cases += 1
    assert cases >= 50


def test_house_i_object_absent_everywhere_empties_candidates_for_good(
    house_i: House, house_ii: House
) -> None:
    foreign = sorted(set(house_ii.vocabulary) - set(house_i.vocabulary))
    assert "bed" in foreign
    op = Operator(house_i, choose_targets(house_i)[0], 0)
    assert op.reply(inform_object("bed")) == DialogAct("not_clear")
    assert op.candidates == 0
    for c in house_i.vocabulary:  # nothing brings a room back
        assert op.reply(inform_object(c)) == DialogAct("not_clear")
    assert op.reply(DialogAct("request_next_act")) == DialogAct("not_clear")
    assert op.believed_room is None and op.commands == [] and not op.done


def test_house_i_contradicting_objects_empty_the_candidates_for_good(house_i: House) -> None:
    masks = room_masks(house_i)
    shared = next(c for c in house_i.vocabulary if bin(masks[c]).count("1") >= 2)
    other = next(c for c in house_i.vocabulary if masks[c] & masks[shared] == 0)
    op = Operator(house_i, choose_targets(house_i)[0], 0)
    assert op.reply(inform_object(shared)).act == "request"
    assert op.reply(inform_object(other)) == DialogAct("not_clear")
    assert all(op.reply(inform_object(c)).act == "not_clear" for c in house_i.vocabulary)
    assert op.candidates == 0 and not op.done


def test_true_room_is_the_viewpoints_region(house_i: House) -> None:
    for v, vp in enumerate(house_i.viewpoints):
        op = Operator(house_i, choose_targets(house_i)[0], v * N_VIEWS + 5)
        assert op.true_room == vp.region
        assert op.candidate_rooms == list(range(len(house_i.rooms)))
