"""A new central algorithm is one class plus one registry entry: the training loop, the
evaluation and checkpoints drive it through the Agent interface alone."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from gvdn.agents import registry
from gvdn.agents.base import Logs, Transitions
from gvdn.experiments import methods
from gvdn.experiments.config import build_config
from gvdn.experiments.training import GroupTrainer


@dataclass(frozen=True)
class GreedyWalkerConfig:
    forward_probability: float = 0.5


class GreedyWalker:
    """A learner-free 'algorithm': forward with some probability, else turn; counts what it sees."""

    def __init__(self, obs_dim: int, n_actions: int, config: GreedyWalkerConfig, seeds: list[int]) -> None:
        self.n_seeds = len(seeds)
        self.config = config
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.seen = np.zeros(self.n_seeds, dtype=np.int64)
        self.episodes = np.zeros(self.n_seeds, dtype=np.int64)

    def act(self, obs: np.ndarray, seeds: np.ndarray, explore: bool, progress: float,
            context: Any = None) -> np.ndarray:  # fmt: skip
        u = np.concatenate([self.rngs[s].random(int((seeds == s).sum())) for s in range(self.n_seeds)])
        return np.where(u < self.config.forward_probability, 4, 1)

    def observe(self, step: Transitions) -> None:
        self.seen += np.bincount(step.seeds, minlength=self.n_seeds)

    def end_episodes(self, navigation: np.ndarray, dialogs: np.ndarray) -> None:
        self.episodes += navigation

    def update(self) -> Logs:
        return {}

    def state_dict(self) -> list[dict[str, Any]]:
        return [{"seen": int(self.seen[i]), "rng": self.rngs[i].bit_generator.state} for i in range(self.n_seeds)]

    def load_state_dict(self, states: list[dict[str, Any]]) -> None:
        for i, s in enumerate(states):
            self.seen[i] = s["seen"]
            self.rngs[i].bit_generator.state = s["rng"]


def test_a_new_algorithm_needs_one_registry_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    entry = registry.CentralEntry("walker", GreedyWalkerConfig, GreedyWalker)
    monkeypatch.setitem(registry.CENTRAL, "walker", entry)
    monkeypatch.setitem(methods.METHODS, "nav-walker", methods.MethodSpec("nav-walker", "walker", "rule", "Nav-Walker"))
    configs = [build_config(method="nav-walker", house="procedural-1-1x2x2", seed=s, frames=400,
                            eval_every=200, eval_episodes=10) for s in (0, 1)]  # fmt: skip
    trainer = GroupTrainer(configs)
    trainer.record_evaluation()
    while trainer.frames < 400:
        trainer.train_step()
    rows = trainer.record_evaluation()
    assert isinstance(trainer.central, GreedyWalker)
    assert trainer.central.seen.tolist() == [400, 400]
    assert trainer.central.episodes.sum() > 0
    assert all(row["dialogs_in_window"] > 0 for row in rows)  # the RBD trigger still asks
    states = trainer.seed_states()
    again = GroupTrainer(configs)
    again.load_seed_states(states)
    assert again.central.seen.tolist() == [400, 400]
