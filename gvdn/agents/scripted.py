"""Scripted central policies: moves drawn at random, no learning (the benchmark's baselines).

`RandomMoves` is an `Agent` of the training loop's interface, so a scripted baseline is
evaluated by the one evaluation path of trained runs (`gvdn.experiments.evaluation.run_episodes`)
with the same episodes, metrics and dialog counts (`gvdn.benchmark.baselines`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import LearnsNothing

UNIFORM_MOVES = (0, 1, 2, 3, 4)
"""left, right, up, down, forward, each equally likely"""
FORWARD_MOVES = (0, 1, 4, 4, 4)
"""left, right, forward, forward, forward: the ask-new-viewpoint script's moves (docs/benchmark.md, "Scripted baselines")"""


class RandomMoves(LearnsNothing):
    """A move drawn uniformly from ``choices`` for every row; each seed draws from its own
    generator (seeded by its seed), so the same seeds give the same moves."""

    def __init__(self, seeds: Sequence[int], choices: Sequence[int] = UNIFORM_MOVES) -> None:
        self.n_seeds = len(seeds)
        self.choices = np.asarray(choices, dtype=np.int64)
        self.seeds = [int(s) for s in seeds]
        self.rngs = [np.random.default_rng([int(s), 0x5C81]) for s in seeds]
        self.moves: NDArray[np.int64] | None = None
        """(rows, steps) moves of each row's own episode (`per_episode`), else None"""
        self.step = 0

    def per_episode(self, noise_seeds: NDArray[np.int64] | None, steps: int) -> None:
        """Draw each row's moves from its own episode (a file's episodes: its noise seed and the
        row's seed), ``steps`` of them, so a row moves the same alone or in any batch; the
        rows are seed-major, as the evaluation lays them out. None: the seeds' streams."""
        self.step = 0
        if noise_seeds is None:
            self.moves = None
            return
        per_seed = len(noise_seeds) // self.n_seeds
        self.moves = np.stack([
            self.choices[np.random.default_rng([int(self.seeds[r // per_seed]), 0x5C81, int(s)])
                         .integers(len(self.choices), size=steps)]
            for r, s in enumerate(np.asarray(noise_seeds).tolist())
        ])  # fmt: skip

    def act(
        self,
        obs: NDArray[np.float32],
        seeds: NDArray[np.int64],
        explore: bool,
        progress: float,
        context: dict[str, Any] | None = None,
    ) -> NDArray[np.int64]:
        """One random move per row, drawn by the row's seed (or its episode: `per_episode`)."""
        if self.moves is not None and len(seeds) == len(self.moves):
            out = self.moves[:, min(self.step, self.moves.shape[1] - 1)].copy()
            self.step += 1
            return out
        out = np.empty(len(seeds), dtype=np.int64)
        for i, rng in enumerate(self.rngs):
            rows = np.flatnonzero(seeds == i)
            out[rows] = self.choices[rng.integers(len(self.choices), size=rows.size)]
        return out

    def state_dict(self) -> list[dict[str, Any]]:
        """The generators' states."""
        return [{"rng": rng.bit_generator.state} for rng in self.rngs]

    def load_state_dict(self, states: list[dict[str, Any]]) -> None:
        """Restore the generators."""
        for rng, state in zip(self.rngs, states, strict=True):
            rng.bit_generator.state = state["rng"]
