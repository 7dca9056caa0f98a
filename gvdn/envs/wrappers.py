"""Policy-side wrappers: following the operator's advice (paper Eq. 3) and the RBD trigger.

Both substitute the action the policy chose, so any Gymnasium agent gets the paper's
behaviour, and both report what really happened in ``info["executed_action"]``.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np

from gvdn.dialog.rule_policy import RuleTrigger
from gvdn.envs.navigation import DIALOG_ACTION
from gvdn.errors import ConfigError
from gvdn.world.navigation import MOVE_NAMES

_MOVE_INDEX = {name: i for i, name in enumerate(MOVE_NAMES)}


class FollowCommands(gym.Wrapper):
    """While the operator's commands are pending, execute the next one instead of the policy.

    Paper Eq. 3: ``a = argmax Q(s, ·)`` when no advised action is pending, else the next advised
    action. ``info`` adds ``executed_action`` (the action index that was stepped),
    ``followed_command`` and ``commands_pending``.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.pending: deque[int] = deque()

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset and forget pending commands."""
        self.pending.clear()
        obs, info = self.env.reset(**kwargs)
        info["commands_pending"] = 0
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the next pending command, or the policy's action when none is pending."""
        followed = bool(self.pending)
        executed = self.pending.popleft() if followed else int(action)
        obs, reward, terminated, truncated, info = self.env.step(executed)
        if executed == DIALOG_ACTION:
            self.pending.extend(_MOVE_INDEX[c] for c in info.get("commands", ()))
        if terminated or truncated:
            self.pending.clear()
        info.update(
            executed_action=executed,
            followed_command=followed,
            commands_pending=len(self.pending),
        )
        return obs, reward, terminated, truncated, info


class AskByRule(gym.Wrapper):
    """The RBD baselines' trigger: a 5-action policy, with dialogs started by `RuleTrigger`.

    Wrap a `FollowCommands`-wrapped navigation env with a dialog mode:
    ``AskByRule(FollowCommands(env))``. The action space becomes the 5 locomotive actions;
    when the trigger fires the wrapper steps ``dialog`` instead of the policy's action.
    ``info`` adds ``asked_by_rule`` (whether this step was a triggered dialog).
    """

    def __init__(self, env: gym.Env, trigger: RuleTrigger | None = None) -> None:
        super().__init__(env)
        if getattr(env.action_space, "n", 0) != DIALOG_ACTION + 1:
            raise ConfigError("AskByRule needs a navigation env with a dialog mode (6 actions)")
        self.trigger = trigger or RuleTrigger()
        self.action_space = gym.spaces.Discrete(DIALOG_ACTION)
        self._viewpoint = ""
        self._pending = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the episode and the trigger."""
        self.trigger.reset()
        obs, info = self.env.reset(**kwargs)
        self._viewpoint, self._pending = info["pose"][0], 0
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step ``dialog`` when the trigger fires, else the policy's action."""
        a = int(np.asarray(action))
        if not 0 <= a < DIALOG_ACTION:
            raise ValueError(
                f"expected a locomotive action in [0, {DIALOG_ACTION}), got {action!r}"
            )
        asked = self.trigger.should_ask(self._viewpoint, self._pending > 0)
        if asked:
            a = DIALOG_ACTION
        obs, reward, terminated, truncated, info = self.env.step(a)
        info.setdefault("executed_action", a)
        info["asked_by_rule"] = asked
        self._viewpoint = info["pose"][0]
        self._pending = info.get("commands_pending", 0)
        return obs, reward, terminated, truncated, info
