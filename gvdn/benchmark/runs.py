"""A trained run's agents on benchmark episodes (``gvdn evaluate RUN --episodes FILE``).

The run's central agent acts on ``gvdn/Navigation-v0`` built with the run's own settings
(features, perception, targets, rewards, operator, step limit, noise); the operator's commands
are followed (`FollowCommands`, Eq. 3), the RBD methods' dialogs are started by the rule
trigger (`AskByRule`) and the learned dialog is the run's dialog DQN, greedy. Each episode is
one environment episode seeded by its own noise seed, so the records are `gvdn.benchmark`'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gvdn.benchmark import EpisodeSet, evaluate
from gvdn.errors import ConfigError


def evaluate_run(trainer: Any, episodes: EpisodeSet) -> dict[str, Any]:
    """Evaluate seed 0 of a `GroupTrainer`'s agents on ``episodes`` (of its one house)."""
    import gymnasium as gym

    from gvdn.envs.wrappers import AskByRule, FollowCommands

    config = trainer.config
    house = trainer.house
    if config.spec.memory:
        raise ConfigError(f"a {config.method} run keeps its dialog memory in the batched evaluation only: "
                          "gvdn evaluate RUN [--house H] (no --episodes FILE yet)")  # fmt: skip
    if len(trainer.houses) > 1 or episodes.scan != house.scan:
        raise ConfigError(f"the episodes are of {episodes.house}; the run plays {config.house}")
    one = np.zeros(1, dtype=np.int64)
    kind = config.spec.dialog
    kwargs: dict[str, Any] = {}
    if kind == "rule":
        kwargs["dialog_policy"] = config.rule_dialog
    if kind == "learned":
        dialog = trainer.dialog_agent
        kwargs["dialog_policy"] = lambda state, info: int(dialog.act(state[None], one, False, 1.0)[0])
    env = gym.make("gvdn/Navigation-v0", house=house, dialog=kind, visual=config.task.visual,
                   perception=config.task.perception, noise=config.task.noise,
                   targets=[t.category for t in trainer.targets], rewards=config.rewards,
                   dialog_rewards=config.dialog_rewards, operator=config.operator,
                   max_steps=config.task.max_steps, max_start_distance=config.task.max_start_distance,
                   **kwargs)  # fmt: skip
    env = FollowCommands(env, config.operator.max_commands)
    if kind == "rule":
        env = AskByRule(env, config.trigger)
    central = trainer.central
    return evaluate(lambda obs: int(central.act(obs[None], one, False, 1.0)[0]), house, episodes, env=env)
