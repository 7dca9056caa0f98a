"""The rule-based dialog (RBD): its script, its trigger, and how well it does on the houses."""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.dialog import RuleDialogPolicy, RuleTrigger, TriggerConfig, action_names, run_dialog, visible_categories
from gvdn.dialog.rbd_stats import rbd_outcomes
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES, pose_index, transitions
from gvdn.world.task import choose_targets, make_target
from gvdn.dialog.vocabulary import dialog_vocabulary

MEASURED_HOUSE_I = {"annotated": 0.795, "line-of-sight": 0.895}
"""RBD success over all poses × default targets of house-I (benchmarks/rbd_success.py), per
perception, with the objects vocabulary (REVERIE's every label gave 0.845 annotated: the
viewpoints that see only ``handrail /otherroom`` are unresolved now, docs/dialog.md §8)"""


def robot_acts(result) -> list[str]:
    return [act.name for speaker, act in result.transcript if speaker == "robot"]


def test_script_greets_then_informs_largest_first(door_house: House) -> None:
    # vp0 sees sink (largest), chair, lamp; the sink alone singles out the kitchen
    assert visible_categories(door_house, 0, "annotated") == ["sink", "chair", "lamp"]
    result = run_dialog(
        door_house,
        make_target(door_house, "clock"),
        pose_index(0, 0, 1),
        RuleDialogPolicy(),
        perception="annotated",
    )
    assert robot_acts(result) == ["greeting", "inform(sink)"] and result.success


def test_script_order_follows_the_perception(door_house: House) -> None:
    # line of sight: vp0 also sees the clock 7.5 m away through the door, smallest, so last
    assert visible_categories(door_house, 0, "line-of-sight") == ["sink", "chair", "lamp", "clock"]
    policy = RuleDialogPolicy(greet=False)
    target = make_target(door_house, "clock")
    for perception in ("annotated", "line-of-sight"):
        result = run_dialog(door_house, target, pose_index(0, 0, 1), policy, perception=perception)
        assert robot_acts(result) == ["inform(sink)"]


def test_script_runs_to_request_thanks_closing_when_unresolved(door_house: House) -> None:
    # vp3 sees the clock first (largest box), which only the living room holds
    result = run_dialog(
        door_house,
        make_target(door_house, "clock"),
        pose_index(3, 0, 1),
        RuleDialogPolicy(),
        perception="annotated",
    )
    assert robot_acts(result) == ["greeting", "inform(clock)"]
    # without informs nothing narrows: greeting, request_next_act, thanks, closing
    quiet = RuleDialogPolicy(max_informs=0)
    result = run_dialog(door_house, make_target(door_house, "clock"), pose_index(0, 0, 1), quiet)
    assert robot_acts(result) == ["greeting", "request_next_act", "thanks", "closing"]
    assert result.turns == 4 and result.total_reward == -20 - 4
    ops = [act.act for speaker, act in result.transcript if speaker == "operator"]
    assert ops == ["greeting", "request", "welcome", "closing"]


def test_script_is_configurable(door_house: House) -> None:
    policy = RuleDialogPolicy(greet=False, request_next_act=False, thank=False, max_informs=1)
    result = run_dialog(door_house, make_target(door_house, "clock"), pose_index(1, 0, 1), policy)
    # vp1: chair first (ambiguous), then the script has nothing left but closing
    assert robot_acts(result) == ["inform(chair)", "closing"]


@pytest.mark.parametrize("perception", ["annotated", "line-of-sight"])
def test_rbd_succeeds_from_most_house_i_poses(house_i: House, perception: str) -> None:
    policy = RuleDialogPolicy()
    wins = total = 0
    for target in choose_targets(house_i):
        for pose in range(house_i.n_poses):
            wins += run_dialog(house_i, target, pose, policy, perception=perception).success
            total += 1
    assert total == 20 * N_VIEWS * 4
    assert wins / total >= MEASURED_HOUSE_I[perception] - 0.03


@pytest.mark.parametrize(("perception", "measured"), [("annotated", 17), ("line-of-sight", 18)])
def test_rbd_succeeds_from_most_house_i_viewpoints(
    house_i: House, perception: str, measured: int
) -> None:
    target = make_target(house_i, "fireplace")
    wins = sum(
        run_dialog(
            house_i, target, pose_index(v, 0, 1), RuleDialogPolicy(), perception=perception
        ).success
        for v in range(house_i.n_viewpoints)
    )
    # the others see nothing that singles out a room
    assert wins >= measured - 1


def test_seeing_through_doors_makes_the_script_name_wrong_rooms_in_house_ii(
    house_ii: House,
) -> None:
    """docs/design.md §4a: with REVERIE's near-only boxes the script never names a wrong room; with line
    of sight it does (measured 16.0 % of all pose × target dialogs), and it succeeds more
    often because 19 viewpoints no longer see nothing (41.8 % → 67.8 %)."""
    annotated = rbd_outcomes(house_ii, "annotated")
    seen = rbd_outcomes(house_ii, "line-of-sight")
    assert annotated["outcomes_all_poses"]["wrong room"] == 0
    assert annotated["viewpoints_seeing_nothing"] == 19 and seen["viewpoints_seeing_nothing"] == 0
    assert seen["wrong_room_rate_all_poses"] >= 0.10
    assert seen["success_rate_all_poses"] >= annotated["success_rate_all_poses"] + 0.15
    assert annotated["dialogs"] == seen["dialogs"] == 50 * N_VIEWS * 4


def test_commands_of_a_correct_dialog_strictly_reduce_the_distance(real_house: House) -> None:
    table = transitions(real_house).next_pose
    checked = 0
    for target in choose_targets(real_house):
        for v in range(real_house.n_viewpoints):
            for view in range(0, N_VIEWS, 5):
                pose = v * N_VIEWS + view
                result = run_dialog(real_house, target, pose, RuleDialogPolicy())
                if not result.success:
                    continue
                assert 1 <= len(result.commands) <= 3
                for command in result.commands:  # noise 0: every command one action closer
                    after = int(table[pose, MOVE_NAMES.index(command)])
                    assert target.distance[after] == target.distance[pose] - 1
                    pose = after
                checked += 1
    assert checked > 100


def _asks(trigger: RuleTrigger, viewpoint: int, pending: bool) -> bool:
    return bool(trigger.fire(np.array([viewpoint]), np.array([pending]))[0])


def test_trigger_asks_on_the_first_step_and_once_per_viewpoint() -> None:
    trigger = RuleTrigger(1, 2)
    assert _asks(trigger, 0, pending=False)  # first step
    assert not _asks(trigger, 0, pending=False)  # already asked here
    assert not _asks(trigger, 1, pending=True)  # never while commands pending
    assert _asks(trigger, 1, pending=False)
    assert not _asks(trigger, 0, pending=False)
    trigger.reset()
    assert _asks(trigger, 0, pending=False)  # a new episode


def test_trigger_is_configurable() -> None:
    late = RuleTrigger(1, 4, TriggerConfig(ask_first=False))
    assert not _asks(late, 0, pending=False)
    assert _asks(late, 0, pending=False)  # not yet asked at viewpoint 0
    always = RuleTrigger(1, 4, TriggerConfig(once_per_viewpoint=False))
    assert all(_asks(always, 0, pending=False) for _ in range(5))
    assert not _asks(always, 0, pending=True)
    capped = RuleTrigger(1, 4, TriggerConfig(max_dialogs=2))
    asked = [_asks(capped, vp, pending=False) for vp in range(4)]
    assert asked == [True, True, False, False]


def test_trigger_resets_only_the_robots_whose_episode_ended() -> None:
    trigger = RuleTrigger(2, 3)
    assert trigger.fire(np.array([0, 0]), np.zeros(2, dtype=bool)).tolist() == [True, True]
    trigger.reset(np.array([True, False]))
    assert trigger.fire(np.array([0, 0]), np.zeros(2, dtype=bool)).tolist() == [True, False]


def test_rule_script_table_is_what_the_policy_says(real_house: House) -> None:
    """The batched script (`rule_scripts`) plays the acts `RuleDialogPolicy` chooses."""
    from gvdn.dialog.rule_policy import rule_scripts

    policy = RuleDialogPolicy()
    table, lengths = rule_scripts(real_house, policy, lambda h, v: visible_categories(h, v, None))
    target = choose_targets(real_house)[0]
    names = list(action_names(dialog_vocabulary(real_house)))
    for v in range(real_house.n_viewpoints):
        said: list[int] = []
        run_dialog(real_house, target, v * 36, lambda s, info: said.append(policy(s, info)) or said[-1])
        assert said == table[v, : len(said)].tolist()
        assert lengths[v] >= len(said) and names[table[v, lengths[v] - 1]] == "closing"
