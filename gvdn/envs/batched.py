"""Many navigation episodes stepped together with array operations.

`BatchedNavigation` follows exactly the rules of `NavigationEnv` (same transition table,
targets, start-pose distribution, rewards, truncation) for N robots at once; the training loop
and the benchmarks use it, and a test checks it against the Gymnasium env step by step.
Dialog activations are the caller's business: `step` takes the dialog outcome of the robots
that asked (their pose does not change), and `observations` gathers the features.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gvdn.envs.rewards import NavigationRewards
from gvdn.world.glove import embed
from gvdn.world.house import House
from gvdn.world.navigation import ACTION_NOISE, N_MOVES, step_poses, transitions
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import Target


class BatchedNavigation:
    """N independent episodes of the navigation task, stepped in lockstep."""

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
        seed: int = 0,
        perception: str | Perception | None = None,
    ) -> None:
        self.house = house
        self.perception = make_perception(perception)
        """what the robots see (the caller's dialogs read it; ``visual`` was built with it)"""
        self.targets = targets
        self.n_envs = n_envs
        self.noise = noise
        self.rewards = rewards or NavigationRewards()
        self.max_steps = max_steps
        self.rng = np.random.default_rng(seed)
        self._table_for: NavigationRewards | None = None
        self._table = np.zeros(12)
        self.table = transitions(house)
        n_poses = house.n_poses
        self.is_target = np.zeros((len(targets), n_poses), dtype=bool)
        for i, t in enumerate(targets):
            self.is_target[i, t.poses] = True
        self.is_target_flat = self.is_target.reshape(-1)
        self.distance = np.stack([t.distance for t in targets]).astype(np.int32)
        longest = max(t.start_poses.size for t in targets)
        self.starts = np.zeros((len(targets), longest), dtype=np.int64)
        self.n_starts = np.array([t.start_poses.size for t in targets], dtype=np.int64)
        for i, t in enumerate(targets):
            self.starts[i, : t.start_poses.size] = t.start_poses
        words = np.stack([embed(t.category) for t in targets]).astype(np.float32)
        # one (targets × poses, dim) table, so that gathering observations is a single take
        self.obs_table = np.concatenate(
            [np.concatenate([visual, np.broadcast_to(w, (n_poses, w.size))], axis=1) for w in words]
        ).astype(np.float32)
        self.obs_dim = int(self.obs_table.shape[1])
        self.poses = np.zeros(n_envs, dtype=np.int64)
        self.target_index = np.zeros(n_envs, dtype=np.int64)
        self.steps = np.zeros(n_envs, dtype=np.int64)
        self.nav_steps = np.zeros(n_envs, dtype=np.int64)
        self.reset(np.ones(n_envs, dtype=bool))

    def reset(self, mask: NDArray[np.bool_]) -> None:
        """Start new episodes where ``mask`` is set: a uniform target, a uniform start pose."""
        n = int(mask.sum())
        if n == 0:
            return
        targets = self.rng.integers(len(self.targets), size=n)
        picks = (self.rng.random(n) * self.n_starts[targets]).astype(np.int64)
        self.target_index[mask] = targets
        self.poses[mask] = self.starts[targets, picks]
        self.steps[mask] = 0
        self.nav_steps[mask] = 0

    def set_episodes(self, targets: NDArray[np.integer], poses: NDArray[np.integer]) -> None:
        """Fix every robot's episode (evaluation on a seeded set of (target, start) pairs)."""
        self.target_index[:] = targets
        self.poses[:] = poses
        self.steps[:] = 0
        self.nav_steps[:] = 0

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
        self.poses = step_poses(self.table, self.poses, locomotive, self.rng, self.noise, moving)
        self.steps += 1
        self.nav_steps += moving
        terminated = self.is_target_flat[self.target_index * self.house.n_poses + self.poses]
        truncated = ~terminated & (self.steps >= self.max_steps)
        return self._rewards(moving, dialog_success, terminated, truncated), terminated, truncated

    def _rewards(
        self,
        moving: NDArray[np.bool_],
        dialog_success: NDArray[np.bool_] | None,
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
    ) -> NDArray[np.float64]:
        """Each robot's reward as one look-up of (step kind, episode end) in a 12-entry table.

        Kind 0 moved, 1 dialog that succeeded, 2 dialog that failed, 3 dialog with no outcome
        given; end 0 running, 1 terminated, 2 truncated. A single gather instead of five
        full-size ``np.where``s; the entries add up in the same order as `NavigationEnv`'s.
        """
        asked = (~moving).view(np.uint8)
        if dialog_success is None:
            kind = asked * np.uint8(3)
        else:
            kind = asked * (np.uint8(2) - np.asarray(dialog_success, dtype=bool).view(np.uint8))
        end = terminated.view(np.uint8) + truncated.view(np.uint8) * np.uint8(2)
        return self._reward_table().take(kind + end * np.uint8(4))

    def _reward_table(self) -> NDArray[np.float64]:
        """The 12 rewards, rebuilt whenever `rewards` is replaced."""
        r = self.rewards
        if self._table_for is not r:
            base = [r.step, 0.0 + r.dialog_ok, 0.0 + r.dialog_fail, 0.0]
            ends = [0.0 + 0.0, r.success + 0.0, 0.0 + r.failure]
            self._table = np.array([b + e for e in ends for b in base], dtype=np.float64)
            self._table_for = r
        return self._table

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
