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
        self.rngs = [np.random.default_rng([int(s), 0x5C81]) for s in seeds]

    def act(
        self,
        obs: NDArray[np.float32],
        seeds: NDArray[np.int64],
        explore: bool,
        progress: float,
        context: dict[str, Any] | None = None,
    ) -> NDArray[np.int64]:
        """One random move per row, drawn by the row's seed."""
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
