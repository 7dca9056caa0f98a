"""The one evaluation path: greedy policies, action noise on, fixed (target, start) episodes.

The training loop's periodic evaluation, `gvdn evaluate` and `gvdn demo` all call
`run_episodes`. Every seed of a group plays the same episodes with its own copy of the
evaluation noise stream (seeded by ``eval_seed``), all robots stepped together; a step
recorder can watch every step (the demo narrates one episode with it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import Agent
from gvdn.agents.hierarchy import Coordinator, DialogOutcome, StepDecision
from gvdn.dialog.session import OperatorFactory
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.rules import World
from gvdn.experiments.config import ExperimentConfig
from gvdn.experiments.dialog_schedule import dialog_streams
from gvdn.world.navigation import N_MOVES
from gvdn.world.task import draw_start


@dataclass
class EvalResult:
    """Per-episode outcomes (rows: seed-major, the episodes of each seed in order)."""

    success: NDArray[np.bool_]
    reward: NDArray[np.float64]
    nav_steps: NDArray[np.int64]
    dialog_turns: NDArray[np.int64]
    dialogs: NDArray[np.int64]
    house: NDArray[np.int64] | None = None
    """each episode's house (index in the world's houses)"""

    @classmethod
    def zeros(cls, n: int) -> EvalResult:
        """An empty result for ``n`` episodes."""
        counts = [np.zeros(n, dtype=np.int64) for _ in range(3)]
        return cls(np.zeros(n, dtype=bool), np.zeros(n), *counts)

    @property
    def success_rate(self) -> float:
        """Fraction of successful episodes."""
        return float(self.success.mean())

    def seed(self, i: int, n_seeds: int) -> EvalResult:
        """The rows of seed ``i`` of ``n_seeds``."""
        n = len(self.success) // n_seeds
        rows = slice(i * n, (i + 1) * n)
        house = None if self.house is None else self.house[rows]
        return EvalResult(self.success[rows], self.reward[rows], self.nav_steps[rows],
                          self.dialog_turns[rows], self.dialogs[rows], house)  # fmt: skip

    def per_house(self, names: list[str]) -> dict[str, float | None]:
        """Success rate in each house (None for a house without an episode)."""
        house = np.zeros(len(self.success), dtype=np.int64) if self.house is None else self.house
        return {n: float(self.success[house == i].mean()) if (house == i).any() else None
                for i, n in enumerate(names)}  # fmt: skip


@dataclass
class StepRecord:
    """One step of the evaluated robots, for a recorder."""

    number: int
    """1-based step of the episode"""
    decision: StepDecision
    actions: NDArray[np.int64]
    poses_before: NDArray[np.int64]
    poses_after: NDArray[np.int64]
    outcome: DialogOutcome | None
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    live: NDArray[np.bool_]
    """robots whose episode was still running at this step"""


Recorder = Callable[[StepRecord], None]


def evaluation_set(world: World, seed: int, n: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Fixed (target, start pose) pairs, drawn as training episodes are drawn (a house, then
    one of its targets, then a start pose); targets are global indices, poses global."""
    rng = np.random.default_rng(seed)
    offsets = world.pose_offset
    if len(world.houses) == 1:
        picked = [(0, int(t)) for t in rng.integers(len(world.targets[0]), size=n)]
    else:
        picked = []
        for _ in range(n):
            h = int(rng.integers(len(world.houses)))
            picked.append((h, int(rng.integers(len(world.targets[h])))))
    first = np.concatenate([[0], np.cumsum([len(ts) for ts in world.targets])[:-1]])
    targets = np.array([first[h] + t for h, t in picked], dtype=np.int64)
    poses = np.array([offsets[h] + draw_start(world.targets[h][t], rng, world.houses[h].name)
                      for h, t in picked], dtype=np.int64)  # fmt: skip
    return targets, poses


def run_episodes(
    world: World,
    config: ExperimentConfig,
    central: Agent,
    dialog: Agent | None,
    episodes: tuple[NDArray[np.int64], NDArray[np.int64]],
    *,
    n_seeds: int = 1,
    noise_seed: int | None = None,
    progress: float = 1.0,
    recorder: Recorder | None = None,
    operator: OperatorFactory | None = None,
    vocabulary: tuple[str, ...] | None = None,
) -> EvalResult:
    """Play the given (target, start) episodes greedily for every seed of the agents.

    Args:
        episodes: target indices and start poses (the same for every seed).
        n_seeds: seeds of the agents (each plays every episode).
        noise_seed: seed of each seed's action-noise stream (default: ``config.eval_seed``).
        progress: the training progress the agents are at (their ε is 0 anyway).
        recorder: called after every step with a `StepRecord` (dialog transcripts included).
        operator: builds each dialog's operator instead of the simulated one (dialogs are then
            played as `DialogSession` objects).
        vocabulary: the dialog vocabulary of the agents (default: the one house's own).
    """
    target_index, poses = episodes
    n = len(target_index)
    seed = config.eval_seed if noise_seed is None else noise_seed
    envs = BatchedNavigation(world, None, None, n, noise=config.task.noise,
                             rewards=config.rewards, max_steps=config.task.max_steps,
                             seed=[seed] * n_seeds, perception=config.task.perception)  # fmt: skip
    envs.set_episodes(np.tile(target_index, n_seeds), np.tile(poses, n_seeds))
    hearing = None
    if config.operator.mishears:  # every seed hears with its own copy of one stream, as noise
        hearing = [np.random.default_rng(dialog_streams(seed)[0]) for _ in range(n_seeds)]
    coord = Coordinator(envs, central, dialog, trigger=config.trigger if config.spec.dialog == "rule" else None,
                        operator=config.operator, dialog_rewards=config.dialog_rewards,
                        record_dialogs=recorder is not None, operator_factory=operator,
                        vocabulary=vocabulary, hearing=hearing)  # fmt: skip
    done = np.zeros(envs.n_envs, dtype=bool)
    result = EvalResult.zeros(envs.n_envs)
    result.house = envs.house_index.copy()
    for number in range(1, config.task.max_steps + 1):
        live = ~done
        step = coord.step(envs.observations(), explore=False, progress=progress, learn=False, live=live)
        decision, actions, asked, outcome = step.decision, step.actions, step.asked, step.outcome
        rewards, terminated, truncated, before = step.rewards, step.terminated, step.truncated, step.poses_before
        result.reward += np.where(live, rewards, 0.0)
        result.nav_steps += live & (actions < N_MOVES)
        if outcome is not None:
            result.dialog_turns += np.where(live, outcome.turns, 0)
            result.dialogs += live & asked
        result.success |= live & terminated
        if recorder is not None:
            recorder(StepRecord(number, decision, actions, before, envs.poses.copy(), outcome,
                                terminated, truncated, live))  # fmt: skip
        done |= terminated | truncated
        if done.all():
            break
    return result
