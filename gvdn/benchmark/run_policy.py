"""A trained run's agents on benchmark episodes (``gvdn evaluate RUN --episodes FILE``).

The run's central agent acts on ``gvdn/Navigation-v0`` built with the run's own settings
(features, perception, targets, rewards, operator, step limit, noise); the operator's commands
are followed (`FollowCommands`, Eq. 3), the RBD methods' dialogs are started by the rule
trigger (`AskByRule`) and the learned dialog is the run's dialog DQN, greedy. Each episode is
one environment episode seeded by its own noise seed, so the records are `gvdn.benchmark`'s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym

from gvdn.benchmark import EpisodeSet, evaluate
from gvdn.envs.wrappers import AskByRule, FollowCommands
from gvdn.errors import ConfigError

if TYPE_CHECKING:
    from gvdn.experiments.policies import Policy


def evaluate_run(policy: Policy, episodes: EpisodeSet) -> dict[str, Any]:
    """Evaluate seed 0 of a run's `Policy` on ``episodes`` (of its one house)."""

    config = policy.config
    house = policy.house
    if config.spec.memory:
        raise ConfigError(f"a {config.method} run keeps its dialog memory in the batched evaluation only: "
                          "gvdn evaluate RUN [--house H] (no --episodes FILE yet)")  # fmt: skip
    if len(policy.houses) > 1 or episodes.scan != house.scan:
        raise ConfigError(f"the episodes are of {episodes.house}; the run plays {config.house}")
    kind = config.spec.dialog
    kwargs: dict[str, Any] = {}
    if kind == "rule":
        kwargs["dialog_policy"] = config.rule_dialog
    if kind == "learned":
        kwargs["dialog_policy"] = lambda state, info: policy.say(state)
    env = gym.make("gvdn/Navigation-v0", house=house, dialog=kind, visual=config.task.visual,
                   perception=config.task.perception, noise=config.task.noise,
                   targets=[t.category for t in policy.targets], rewards=config.rewards,
                   dialog_rewards=config.dialog_rewards, operator=config.operator,
                   max_steps=config.task.max_steps, max_start_distance=config.task.max_start_distance,
                   **kwargs)  # fmt: skip
    env = FollowCommands(env, config.operator.max_commands)
    if kind == "rule":
        env = AskByRule(env, config.trigger)
    return evaluate(policy.act, house, episodes, env=env)
