"""The rules of a navigation episode, once: for the Gymnasium env and for batches of robots.

`EpisodeRules` holds what defines an episode of a house — its targets and their poses, the
start poses, the observation table, the 50-step limit and the rewards — and judges a step:
success is reaching a target pose (judged after every step, dialogs included), truncation is
the step limit without success, and the reward is one look-up in a 12-entry table of
(step kind, episode end). `NavigationEnv` (one robot, plain Python numbers: a step costs a
microsecond) calls `outcome`; `BatchedNavigation` (arrays) calls `outcomes`. Both read the
same tables, so they cannot disagree on a rule.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gvdn.envs.rewards import NavigationRewards
from gvdn.world.glove import embed
from gvdn.world.house import House
from gvdn.world.navigation import transitions
from gvdn.world.task import Target

MOVED, DIALOG_OK, DIALOG_FAILED, DIALOG_UNJUDGED = range(4)
"""step kinds: a locomotive step, a dialog that succeeded / failed / whose outcome is not given"""
RUNNING, TERMINATED, TRUNCATED = range(3)
"""episode ends"""


def reward_table(rewards: NavigationRewards) -> NDArray[np.float64]:
    """The 12 rewards ``table[kind + 4 * end]`` (the entries add up as `NavigationEnv` did)."""
    r = rewards
    base = [r.step, 0.0 + r.dialog_ok, 0.0 + r.dialog_fail, 0.0]
    ends = [0.0 + 0.0, r.success + 0.0, 0.0 + r.failure]
    return np.array([b + e for e in ends for b in base], dtype=np.float64)


class EpisodeRules:
    """Targets, starts, observations, success, truncation and rewards of a house's episodes."""

    def __init__(
        self,
        house: House,
        targets: list[Target],
        visual: NDArray[np.float32],
        rewards: NavigationRewards | None = None,
        max_steps: int = 50,
    ) -> None:
        self.house = house
        self.visual = visual
        self.rewards = rewards or NavigationRewards()
        self.max_steps = max_steps
        self.table = transitions(house)
        self.next_pose: list[list[int]] = self.table.next_pose.tolist()
        self.targets: list[Target] = []
        self.target_sets: list[frozenset[int]] = []
        self.distance_lists: list[list[int]] = []
        self.obs: list[NDArray[np.float32]] = []
        for t in targets:
            self.add_target(t)
        self._rewards_for: NavigationRewards | None = None
        self._reward_list: list[float] = []
        self._reward_array = np.zeros(12)
        self._arrays: tuple[NDArray, ...] | None = None

    def add_target(self, target: Target) -> int:
        """Add a target (its tables) and return its index."""
        n = self.house.n_poses
        word = np.broadcast_to(embed(target.category), (n, embed(target.category).size))
        table = np.ascontiguousarray(np.concatenate([self.visual, word], axis=1), dtype=np.float32)
        table.setflags(write=False)
        self.targets.append(target)
        self.obs.append(table)
        self.target_sets.append(frozenset(int(p) for p in target.poses))
        self.distance_lists.append(target.distance.astype(int).tolist())
        self._arrays = None
        return len(self.targets) - 1

    @property
    def obs_dim(self) -> int:
        """Observation size: visual feature + word vector."""
        return int(self.obs[0].shape[1])

    def rewards_table(self) -> NDArray[np.float64]:
        """The 12 rewards, rebuilt whenever `rewards` is replaced."""
        if self._rewards_for is not self.rewards:
            self._reward_array = reward_table(self.rewards)
            self._reward_list = self._reward_array.tolist()
            self._rewards_for = self.rewards
        return self._reward_array

    # -- one robot ---------------------------------------------------------------------------

    def outcome(self, kind: int, target: int, pose: int, steps: int) -> tuple[float, bool, bool]:
        """(reward, terminated, truncated) of one robot's step (``steps`` counts it)."""
        self.rewards_table()
        terminated = pose in self.target_sets[target]
        truncated = not terminated and steps >= self.max_steps
        end = TERMINATED if terminated else TRUNCATED if truncated else RUNNING
        return self._reward_list[kind + 4 * end], terminated, truncated

    # -- many robots -------------------------------------------------------------------------

    def arrays(self) -> tuple[NDArray, ...]:
        """``(is_target_flat, distance, starts, n_starts, obs_table)`` for batched use."""
        if self._arrays is None:
            n_poses = self.house.n_poses
            is_target = np.zeros((len(self.targets), n_poses), dtype=bool)
            for i, t in enumerate(self.targets):
                is_target[i, t.poses] = True
            distance = np.stack([t.distance for t in self.targets]).astype(np.int32)
            longest = max(t.start_poses.size for t in self.targets)
            starts = np.zeros((len(self.targets), longest), dtype=np.int64)
            for i, t in enumerate(self.targets):
                starts[i, : t.start_poses.size] = t.start_poses
            n_starts = np.array([t.start_poses.size for t in self.targets], dtype=np.int64)
            # one (targets × poses, dim) table: gathering observations is a single take
            obs_table = np.concatenate(self.obs).astype(np.float32)
            self._arrays = (is_target.reshape(-1), distance, starts, n_starts, obs_table)
        return self._arrays

    def outcomes(
        self,
        kind: NDArray[np.uint8],
        targets: NDArray[np.int64],
        poses: NDArray[np.int64],
        steps: NDArray[np.int64],
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """`outcome` for arrays of robots."""
        is_target = self.arrays()[0]
        terminated = is_target[targets * self.house.n_poses + poses]
        truncated = ~terminated & (steps >= self.max_steps)
        end = terminated.view(np.uint8) + truncated.view(np.uint8) * np.uint8(2)
        return self.rewards_table().take(kind + end * np.uint8(4)), terminated, truncated
