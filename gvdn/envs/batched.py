"""Many navigation episodes stepped together with array operations.

`BatchedNavigation` steps N robots by the rules of `EpisodeRules` (the same tables and the
same judgement as `NavigationEnv`; a test checks the two step by step). Its robots may belong
to several *streams* (the seeds of a seed group, SPEC §11): robots ``[s·n, (s+1)·n)`` draw their
action noise and new episodes from stream ``s``'s own generator, in the same order as a batch
with that stream alone, so a seed's episodes do not depend on the group it is trained in.
Dialog activations are the caller's business: `step` takes the dialog outcome of the robots
that asked (their pose does not change), and `observations` gathers the features.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gvdn.envs.rewards import NavigationRewards
from gvdn.envs.rules import DIALOG_UNJUDGED, EpisodeRules
from gvdn.world.house import House
from gvdn.world.navigation import ACTION_NOISE, N_MOVES, move_poses
from gvdn.world.task import Target


class BatchedNavigation:
    """``n_envs`` robots per stream, ``len(seeds)`` streams, stepped in lockstep."""

    def __init__(
        self,
        house: House,
        targets: list[Target],
        visual: NDArray[np.float32],
        n_envs: int,
        *,
        noise: float = ACTION_NOISE,
        rewards: NavigationRewards | None = None,
        max_steps: int = 50,
        seed: int | Sequence[int] = 0,
    ) -> None:
        self.house = house
        self.rules = EpisodeRules(house, targets, visual, rewards, max_steps)
        self.targets = self.rules.targets
        seeds = [seed] if isinstance(seed, int | np.integer) else list(seed)
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.per_stream = n_envs
        self.n_envs = n_envs * len(seeds)
        self.noise = noise
        self.max_steps = max_steps
        self.table = self.rules.table
        self.is_target_flat, self.distance, self.starts, self.n_starts, self.obs_table = (
            self.rules.arrays()
        )
        self.obs_dim = int(self.obs_table.shape[1])
        self.poses = np.zeros(self.n_envs, dtype=np.int64)
        self.target_index = np.zeros(self.n_envs, dtype=np.int64)
        self.steps = np.zeros(self.n_envs, dtype=np.int64)
        self.nav_steps = np.zeros(self.n_envs, dtype=np.int64)
        self.stream = np.repeat(np.arange(len(seeds)), n_envs)
        """the stream (seed) of each robot"""
        self.reset(np.ones(self.n_envs, dtype=bool))

    @property
    def rewards(self) -> NavigationRewards:
        """The rewards (replace through ``rules.rewards``)."""
        return self.rules.rewards

    @property
    def rng(self) -> np.random.Generator:
        """The generator of a one-stream batch."""
        if len(self.rngs) != 1:
            raise AttributeError("a batch of several streams has one generator per stream: rngs")
        return self.rngs[0]

    def _streams(self, mask: NDArray[np.bool_]) -> list[tuple[int, NDArray[np.bool_]]]:
        """(stream, its part of ``mask``) for the streams that have a robot in ``mask``."""
        n = self.per_stream
        parts = [(s, mask[s * n : (s + 1) * n]) for s in range(len(self.rngs))]
        return [(s, m) for s, m in parts if m.any()]

    def reset(self, mask: NDArray[np.bool_]) -> None:
        """Start new episodes where ``mask`` is set: a uniform target, a uniform start pose."""
        n = self.per_stream
        for s, part in self._streams(mask):
            rng = self.rngs[s]
            k = int(part.sum())
            targets = rng.integers(len(self.targets), size=k)
            picks = (rng.random(k) * self.n_starts[targets]).astype(np.int64)
            rows = s * n + np.flatnonzero(part)
            self.target_index[rows] = targets
            self.poses[rows] = self.starts[targets, picks]
        self.steps[mask] = 0
        self.nav_steps[mask] = 0

    def set_episodes(self, targets: NDArray[np.integer], poses: NDArray[np.integer]) -> None:
        """Fix every robot's episode (evaluation on a seeded set of (target, start) pairs)."""
        self.target_index[:] = targets
        self.poses[:] = poses
        self.steps[:] = 0
        self.nav_steps[:] = 0

    def noise_ok(self) -> NDArray[np.bool_] | None:
        """Which robots' actions succeed this step: one uniform per robot from its stream."""
        if self.noise <= 0.0:
            return None
        if len(self.rngs) == 1:
            return self.rngs[0].random(self.n_envs, dtype=np.float32) >= self.noise
        draws = [rng.random(self.per_stream, dtype=np.float32) for rng in self.rngs]
        return np.concatenate(draws) >= self.noise

    def step(
        self,
        actions: NDArray[np.integer],
        dialog_success: NDArray[np.bool_] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """Step every robot; return (rewards, terminated, truncated). Does not reset.

        Args:
            actions: one action per robot; ``N_MOVES`` (5) = a dialog activation.
            dialog_success: per robot, whether its dialog succeeded (read where it asked).
        """
        moving = actions < N_MOVES
        locomotive = np.minimum(actions, N_MOVES - 1)
        self.poses = move_poses(self.table, self.poses, locomotive, self.noise_ok(), moving)
        self.steps += 1
        self.nav_steps += moving
        asked = (~moving).view(np.uint8)
        if dialog_success is None:
            kind = asked * np.uint8(DIALOG_UNJUDGED)
        else:
            kind = asked * (np.uint8(2) - np.asarray(dialog_success, dtype=bool).view(np.uint8))
        return self.rules.outcomes(kind, self.target_index, self.poses, self.steps)

    def observations(self, out: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
        """The (n_envs, obs_dim) observations: visual feature of the pose ⊕ target word."""
        if out is None:
            out = np.empty((self.n_envs, self.obs_dim), dtype=np.float32)
        rows = self.target_index * self.house.n_poses + self.poses
        # mode="clip" skips numpy's wrap-around index path: 5x faster, rows are always valid
        return np.take(self.obs_table, rows, axis=0, out=out, mode="clip")

    def optimal_distance(self) -> NDArray[np.int32]:
        """Each robot's current optimal distance to its target."""
        return self.distance[self.target_index, self.poses]

    def state_dict(self, stream: int) -> dict[str, object]:
        """One stream's robots and generator (for its seed's checkpoint)."""
        rows = slice(stream * self.per_stream, (stream + 1) * self.per_stream)
        return {
            "poses": self.poses[rows].copy(),
            "target_index": self.target_index[rows].copy(),
            "steps": self.steps[rows].copy(),
            "nav_steps": self.nav_steps[rows].copy(),
            "rng": self.rngs[stream].bit_generator.state,
        }

    def load_state_dict(self, stream: int, state: dict[str, object]) -> None:
        """Restore one stream."""
        rows = slice(stream * self.per_stream, (stream + 1) * self.per_stream)
        for name in ("poses", "target_index", "steps", "nav_steps"):
            getattr(self, name)[rows] = np.asarray(state[name])
        self.rngs[stream].bit_generator.state = state["rng"]  # type: ignore[assignment]
