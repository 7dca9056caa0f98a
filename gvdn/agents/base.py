"""The one interface every agent of the training loop has, and the data it exchanges.

An agent holds the networks of a *group* of seeds (one seed is a group of one). Observations
come as flat rows with the index of the seed each row belongs to; the training loop lays the
central agent's rows out seed-major (seed 0's robots first), the dialog agent's rows are the
dialog turns of whichever robots are talking. An agent

* ``act``\\ s on a batch of observations,
* ``observe``\\ s the transitions of one step,
* is told how many navigation episodes and dialogs of each seed ended (``end_episodes``),
* ``update``\\ s itself when its own schedule says so (and returns what it logged),
* has ``state_dict`` / ``load_state_dict``, one dict per seed, so that every seed keeps its own
  checkpoint and can be resumed in any group.

The loop never asks what kind of agent it drives. A new algorithm is one file with a class that
has these methods, plus one entry in `gvdn.agents.registry`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray


@dataclass(kw_only=True)
class Transitions:
    """One step of experience, one row per robot (or per dialog turn). Built with keywords only:
    nine arrays of the same length are too easy to pass in the wrong order."""

    seeds: NDArray[np.int64]
    """the seed (group index) each row belongs to"""
    obs: NDArray[np.float32]
    actions: NDArray[np.int64]
    rewards: NDArray[np.float64]
    next_obs: NDArray[np.float32]
    """the observation after the step, before an ended episode is reset"""
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    learn: NDArray[np.bool_]
    """rows the agent learns from: its own action space, not a dialog forced by the RBD trigger"""
    chosen: NDArray[np.bool_]
    """rows whose action the policy chose (not an executed operator command)"""


class Arithmetic(NamedTuple):
    """What an agent's updates have computed so far (for ``gvdn bench --train --limit``)."""

    flop: float
    """FLOP of the update steps so far, summed over the seeds (the products that every
    implementation must do: forward passes and weight gradients)"""
    steps: int
    """update steps so far, summed over the seeds"""
    shape: tuple[int, int, int]
    """``(rows, in, hidden)`` of the products that dominate a step: ``(rows, in) @ (in, hidden)``"""
    formula: str
    """one step's FLOP as a formula, with its numbers"""


Logs = dict[str, NDArray[np.float64]]
"""per-seed values of one update, NaN for seeds that did not update"""


class Agent(Protocol):
    """What the training loop and the evaluation need of an agent."""

    n_seeds: int

    def act(
        self,
        obs: NDArray[np.float32],
        seeds: NDArray[np.int64],
        explore: bool,
        progress: float,
        context: dict[str, Any] | None = None,
    ) -> NDArray[np.int64]:
        """One action per row; ``progress`` is the fraction of the frame budget used.
        ``context`` is what a rule-based agent reads besides the observation (a dialog
        batch's ``{"viewpoints", "turns"}``, `gvdn.dialog.batch.DialogBatch.context`);
        learned agents ignore it."""
        ...

    def observe(self, step: Transitions) -> None:
        """Take the transitions of one step."""
        ...

    def end_episodes(self, navigation: NDArray[np.int64], dialogs: NDArray[np.int64]) -> None:
        """Per seed, how many navigation episodes and dialogs ended in the last step."""
        ...

    def update(self) -> Logs:
        """Learn what is due by the agent's own schedule; return its logged values."""
        ...

    def state_dict(self) -> list[dict[str, Any]]:
        """One checkpoint dict per seed."""
        ...

    def load_state_dict(self, states: list[dict[str, Any]]) -> None:
        """Restore every seed from `state_dict` dicts (of any group)."""
        ...


class LearnsNothing:
    """The learning half of `Agent` for scripted agents (the RBD dialog, random moves)."""

    def observe(self, step: Transitions) -> None:
        """Nothing to learn."""

    def end_episodes(self, navigation: NDArray[np.int64], dialogs: NDArray[np.int64]) -> None:
        """Nothing to count."""

    def update(self) -> Logs:
        """Nothing to update."""
        return {}


def seed_rows(seeds: NDArray[np.int64], n_seeds: int) -> tuple[NDArray[np.int64], int, bool]:
    """(rows per seed, the largest count, whether rows are seed-major with equal counts)."""
    counts = np.bincount(seeds, minlength=n_seeds)
    n = int(counts.max()) if counts.size else 0
    dense = bool(
        n * n_seeds == len(seeds) and (counts == n).all() and (np.diff(seeds) >= 0).all()
    )
    return counts, n, dense


def nan_logs(n_seeds: int, *keys: str) -> Logs:
    """Logs with every value missing."""
    return {k: np.full(n_seeds, np.nan) for k in keys}
