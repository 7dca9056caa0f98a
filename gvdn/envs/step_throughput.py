"""Navigation throughput: how many environment steps a second the simulator delivers.

Two ways of stepping are measured, one function each, so that further measurements (training
throughput) can be added alongside without touching these:

* `single_env_steps_per_s` — one ``gymnasium.make("gvdn/Navigation-v0")`` env (with the wrappers
  ``make`` adds), random actions, resetting finished episodes: what a Gymnasium user gets;
* `batched_steps_per_s` — `BatchedNavigation` with N robots in lockstep: pose transitions
  (noise 0.1), rewards, done flags and the reset of finished episodes every step, optionally
  with the observation features gathered into a preallocated array: what training uses.

Every figure is measured on one core: `pin_to_one_core` restricts the process to a single CPU
(numpy runs these element-wise operations single-threaded anyway, and there is no torch here).
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.setup import resolve_house
from gvdn.world.features import feature_table
from gvdn.world.house import House
from gvdn.world.navigation import N_MOVES
from gvdn.world.task import choose_targets

DEFAULT_HOUSE = "house-II"
DEFAULT_SECONDS = 2.0
DEFAULT_N_ENVS: tuple[int, ...] = (1, 64, 1024, 65536)
_ACTION_BLOCKS = 16
"""distinct pre-drawn action arrays cycled through (drawing actions is not the env's cost)"""


@dataclass(frozen=True)
class BatchedFigures:
    """Throughput of `BatchedNavigation` with ``n_envs`` robots (steps = robot-steps)."""

    n_envs: int
    steps_per_s: float
    with_features_steps_per_s: float


def pin_to_one_core() -> int | None:
    """Restrict this process to one CPU (the lowest allowed); return it, None if unsupported."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return cpu


def _timed(step: Callable[[], int], seconds: float) -> float:
    """Call ``step`` (which returns the steps it made) for about ``seconds``; steps per second."""
    step()  # warm-up: caches, lazy tables
    steps = 0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        steps += step()
        now = time.perf_counter()
        if now >= deadline:
            return steps / (now - start)


def single_env_steps_per_s(
    house: str | House = DEFAULT_HOUSE,
    seconds: float = DEFAULT_SECONDS,
    data_dir: str | Path | None = None,
    chunk: int = 1000,
) -> float:
    """Steps per second of one env made by ``gymnasium.make``, random actions, with resets."""
    env = gym.make("gvdn/Navigation-v0", house=resolve_house(house, data_dir))
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(N_MOVES, size=chunk).tolist()

    def run_chunk() -> int:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return chunk

    try:
        return _timed(run_chunk, seconds)
    finally:
        env.close()


def batched_steps_per_s(
    house: str | House,
    n_envs: int,
    seconds: float = DEFAULT_SECONDS,
    *,
    with_features: bool = False,
    data_dir: str | Path | None = None,
) -> float:
    """Robot-steps per second of `BatchedNavigation`: step, rewards, done flags, resets
    (and, with ``with_features``, the observations gathered into a preallocated array)."""
    h = resolve_house(house, data_dir)
    batch = BatchedNavigation(h, choose_targets(h), feature_table(h), n_envs, seed=0)
    rng = np.random.default_rng(0)
    blocks = [rng.integers(N_MOVES, size=n_envs) for _ in range(_ACTION_BLOCKS)]
    obs = np.empty((n_envs, batch.obs_dim), dtype=np.float32)
    cycle = itertools.cycle(blocks)

    def run_step() -> int:
        _, terminated, truncated = batch.step(next(cycle))
        batch.reset(terminated | truncated)
        if with_features:
            batch.observations(obs)
        return n_envs

    return _timed(run_step, seconds)


def batched_figures(
    house: str | House, n_envs: int, seconds: float, data_dir: str | Path | None = None
) -> BatchedFigures:
    """Both batched figures (without and with the feature gather) for one batch size."""
    return BatchedFigures(
        n_envs=n_envs,
        steps_per_s=batched_steps_per_s(house, n_envs, seconds, data_dir=data_dir),
        with_features_steps_per_s=batched_steps_per_s(
            house, n_envs, seconds, with_features=True, data_dir=data_dir
        ),
    )


def navigation_benchmark(
    house: str = DEFAULT_HOUSE,
    seconds: float = DEFAULT_SECONDS,
    n_envs: Sequence[int] = DEFAULT_N_ENVS,
    data_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The ``gvdn bench --json`` document: single-env and batched navigation throughput.

    ``progress`` (if given) is told what is being measured before each measurement.
    """
    say = progress or (lambda _: None)
    say(f"{house}: single env through gymnasium.make")
    single = single_env_steps_per_s(house, seconds, data_dir)
    batched = []
    for n in n_envs:
        say(f"{house}: BatchedNavigation with {n} envs")
        batched.append(asdict(batched_figures(house, n, seconds, data_dir)))
    return {"house": house, "single_env_steps_per_s": single, "batched": batched}
