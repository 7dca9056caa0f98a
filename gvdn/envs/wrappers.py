"""Policy-side wrappers: following the operator's advice (paper Eq. 3) and the RBD trigger.

Both substitute the action the policy chose, so any Gymnasium agent gets the paper's
behaviour, and both report what really happened in ``info["executed_action"]``. They are the
one-robot case of the classes the training loop uses for all its robots (`CommandQueues`,
`RuleTrigger`), and both choose through the hierarchy's one precedence rule
(`gvdn.envs.commands.decide`, docs/design.md §14), so the rules are the same code.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from gvdn.dialog.rule_policy import RuleTrigger, TriggerConfig
from gvdn.dialog.visible import DialogHelp
from gvdn.envs.commands import CommandQueues, decide
from gvdn.errors import ConfigError
from gvdn.world.navigation import DIALOG_ACTION


class FollowCommands(gym.Wrapper):
    """While the operator's commands are pending, execute the next one instead of the policy.

    Paper Eq. 3: ``a = argmax Q(s, ·)`` when no advised action is pending, else the next advised
    action. ``info`` adds ``executed_action`` (the action index that was stepped),
    ``followed_command`` and ``commands_pending``.
    """

    def __init__(self, env: gym.Env, max_commands: int = 3) -> None:
        super().__init__(env)
        self.queue = CommandQueues(1, max_commands)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset and forget pending commands."""
        self.queue.clear()
        obs, info = self.env.reset(**kwargs)
        info["commands_pending"] = 0
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the next pending command, or the policy's action when none is pending."""
        chosen, commanded, _ = decide(np.array([int(np.asarray(action))]), self.queue)
        executed, followed = int(chosen[0]), bool(commanded[0])
        obs, reward, terminated, truncated, info = self.env.step(executed)
        if executed == DIALOG_ACTION and info.get("commands"):
            self.queue.push(0, info["commands"])
        if terminated or truncated:
            self.queue.clear()
        info.update(
            executed_action=executed,
            followed_command=followed,
            commands_pending=self.queue.remaining(0),
        )
        return obs, reward, terminated, truncated, info


class AskByRule(gym.Wrapper):
    """The RBD baselines' trigger: a 5-action policy, with dialogs started by `RuleTrigger`.

    Wrap a `FollowCommands`-wrapped navigation env with a dialog mode:
    ``AskByRule(FollowCommands(env))``. The action space becomes the 5 locomotive actions;
    when the trigger fires the wrapper steps ``dialog`` instead of the policy's action.
    ``info`` adds ``asked_by_rule`` (whether this step was a triggered dialog).
    """

    def __init__(self, env: gym.Env, trigger: TriggerConfig | None = None) -> None:
        super().__init__(env)
        if getattr(env.action_space, "n", 0) != DIALOG_ACTION + 1:
            raise ConfigError("AskByRule needs a navigation env with a dialog mode (6 actions)")
        self.house = env.unwrapped.house
        self.trigger = RuleTrigger(1, self.house.n_viewpoints, trigger)
        self.help = DialogHelp(1, self.trigger.config.help)
        """what the robot can tell of its dialogs, for the ask-again rule (`gvdn.dialog.visible`)"""
        self.action_space = gym.spaces.Discrete(DIALOG_ACTION)
        self._viewpoint = 0
        self._pose: tuple[Any, ...] = ()
        self._pending = False

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the episode and the trigger."""
        self.trigger.reset()
        self.help.reset(np.ones(1, dtype=bool))
        obs, info = self.env.reset(**kwargs)
        self._viewpoint, self._pending = self.house.viewpoint_index[info["pose"][0]], False
        self._pose = tuple(info["pose"])
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step ``dialog`` when the trigger fires, else the policy's action."""
        a = int(np.asarray(action))
        if not 0 <= a < DIALOG_ACTION:
            raise ValueError(
                f"expected a locomotive action in [0, {DIALOG_ACTION}), got {action!r}"
            )
        chosen, _, triggered = decide(np.array([a]), None, self.trigger, np.array([self._viewpoint]),
                                      pending=np.array([self._pending]))  # fmt: skip
        a, asked = int(chosen[0]), bool(triggered[0])
        before, at = self._pose, np.array([self._viewpoint])
        obs, reward, terminated, truncated, info = self.env.step(a)
        info.setdefault("executed_action", a)
        info["asked_by_rule"] = asked
        # the ask-again rule, from what the robot can tell (the hierarchy's `Coordinator.step`)
        if info["executed_action"] == DIALOG_ACTION:
            helped = self.help.after_dialog(np.ones(1, dtype=bool), np.array([len(info.get("commands", []))]), at)
            self.trigger.helped(helped, at)
        else:
            moved = np.array([int(tuple(info["pose"]) != before)])  # the pose changed: 1, else 0
            rows, where = self.help.after_move(np.array([bool(info.get("followed_command"))]),
                                               np.zeros(1, dtype=np.int64), moved)  # fmt: skip
            self.trigger.failed(rows, where)
        self._pose = tuple(info["pose"])
        self._viewpoint = self.house.viewpoint_index[info["pose"][0]]
        self._pending = info.get("commands_pending", 0) > 0
        return obs, reward, terminated, truncated, info
