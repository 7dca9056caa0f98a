"""FollowCommands (paper Eq. 3) and AskByRule (the RBD baselines' trigger)."""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.dialog.rule_policy import TriggerConfig
from gvdn.envs import DIALOG_ACTION, AskByRule, FollowCommands, NavigationEnv
from gvdn.errors import ConfigError
from gvdn.world.house import House
from gvdn.world.navigation import MOVE_NAMES

LOUNGE = ("c9e8dc09263e4d0da77d16de0ecddd39", 3, 1)
"""a house-I pose where the rule-based dialog yields right, right, right toward the fireplace"""
RIGHT = MOVE_NAMES.index("right")
LEFT = MOVE_NAMES.index("left")


def nav(house: House, **kwargs) -> NavigationEnv:
    return NavigationEnv(house, dialog="rule", noise=0.0, **kwargs)


def test_follow_commands_executes_exactly_the_pending_commands(house_i: House) -> None:
    env = FollowCommands(nav(house_i))
    _, info = env.reset(options={"target": "fireplace", "start_pose": LOUNGE})
    assert info["commands_pending"] == 0
    start_distance = info["optimal_distance"]
    _, _, _, _, info = env.step(DIALOG_ACTION)
    assert info["executed_action"] == DIALOG_ACTION and not info["followed_command"]
    assert info["commands"] == ["right", "right", "right"] and info["commands_pending"] == 3
    distances = []
    for pending in (2, 1, 0):
        _, _, _, _, info = env.step(LEFT)  # the policy says left; the command wins
        assert info["executed_action"] == RIGHT and info["followed_command"]
        assert info["commands_pending"] == pending
        distances.append(info["optimal_distance"])
    assert distances == [start_distance - 1, start_distance - 2, start_distance - 3]
    assert info["pose"] == (LOUNGE[0], 6, 1)
    _, _, _, _, info = env.step(LEFT)  # control is back with the policy
    assert info["executed_action"] == LEFT and not info["followed_command"]
    assert info["pose"] == (LOUNGE[0], 5, 1)


def test_follow_commands_ignores_a_dialog_request_while_commands_are_pending(
    house_i: House,
) -> None:
    env = FollowCommands(nav(house_i))
    env.reset(options={"target": "fireplace", "start_pose": LOUNGE})
    env.step(DIALOG_ACTION)
    _, _, _, _, info = env.step(DIALOG_ACTION)
    assert info["executed_action"] == RIGHT and info["dialogs"] == 1


def test_follow_commands_returns_control_after_a_dialog_without_commands(house_i: House) -> None:
    env = FollowCommands(nav(house_i, perception="annotated"))
    env.reset(
        options={"target": "fireplace", "start_pose": ("286b0c2d9a46408ba80b6ccebb21e582", 0, 1)}
    )
    _, _, _, _, info = env.step(DIALOG_ACTION)  # this viewpoint has no REVERIE box
    assert info["commands"] == [] and info["commands_pending"] == 0
    _, _, _, _, info = env.step(LEFT)
    assert info["executed_action"] == LEFT and not info["followed_command"]


def test_follow_commands_drops_commands_when_the_episode_ends(house_i: House) -> None:
    env = FollowCommands(nav(house_i, max_steps=2))
    env.reset(options={"target": "fireplace", "start_pose": LOUNGE})
    env.step(DIALOG_ACTION)
    _, _, _, truncated, info = env.step(LEFT)
    assert truncated and info["followed_command"] and info["commands_pending"] == 0
    _, info = env.reset(options={"target": "fireplace", "start_pose": LOUNGE})
    _, _, _, _, info = env.step(LEFT)
    assert info["executed_action"] == LEFT and not info["followed_command"]


def test_ask_by_rule_follows_the_trigger(house_i: House) -> None:
    """Over random 5-action policies: a dialog exactly when no command is pending and the
    robot has not asked at its viewpoint in this episode (first step included)."""
    env = AskByRule(FollowCommands(nav(house_i)))
    assert env.action_space.n == 5
    rng = np.random.default_rng(0)
    dialogs = followed = 0
    for episode in range(6):
        _, info = env.reset(seed=episode)
        asked_at: set[str] = set()
        pending, done = 0, False
        while not done:
            viewpoint = info["pose"][0]
            expect_ask = pending == 0 and viewpoint not in asked_at
            action = int(rng.integers(5))
            _, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            assert info["asked_by_rule"] == expect_ask
            if expect_ask:
                asked_at.add(viewpoint)
                assert info["executed_action"] == DIALOG_ACTION
                dialogs += 1
            elif pending:
                assert info["followed_command"] and info["executed_action"] != DIALOG_ACTION
                followed += 1
            else:
                assert info["executed_action"] == action
            pending = info["commands_pending"]
    assert dialogs >= 6 and followed > 0


def test_ask_by_rule_first_step_and_configurable_trigger(house_i: House) -> None:
    env = AskByRule(FollowCommands(nav(house_i)))
    env.reset(options={"target": "fireplace", "start_pose": LOUNGE})
    _, _, _, _, info = env.step(LEFT)
    assert info["executed_action"] == DIALOG_ACTION and info["commands"] == ["right"] * 3
    late = AskByRule(FollowCommands(nav(house_i)), TriggerConfig(ask_first=False))
    late.reset(options={"target": "fireplace", "start_pose": LOUNGE})
    _, _, _, _, info = late.step(LEFT)
    assert info["executed_action"] == LEFT and not info["asked_by_rule"]
    _, _, _, _, info = late.step(LEFT)  # still at the start viewpoint, not yet asked there
    assert info["asked_by_rule"]


def test_ask_by_rule_needs_a_dialog_env_and_locomotive_actions(house_i: House) -> None:
    with pytest.raises(ConfigError):
        AskByRule(FollowCommands(NavigationEnv(house_i)))
    env = AskByRule(FollowCommands(nav(house_i)))
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(DIALOG_ACTION)
