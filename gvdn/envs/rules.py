"""The rules of a navigation episode, once: for the Gymnasium env and for batches of robots.

`EpisodeRules` holds what defines an episode — its houses, their targets and target poses, the
start poses, the observation tables, the 50-step limit and the rewards — and judges a step:
success is reaching a target pose (judged after every step, dialogs included), truncation is
the step limit without success, and the reward is one look-up in a 12-entry table of
(step kind, episode end). `NavigationEnv` (one robot, plain Python numbers: a step costs a
microsecond) calls `outcome`; `BatchedNavigation` (arrays) calls `outcomes`. Both read the
same tables, so they cannot disagree on a rule.

Several houses (docs/design.md §9: a house is drawn per episode) share one index space: house ``h``'s
pose ``p`` is the *global* pose ``pose_offset[h] + p`` (a multiple of 36 apart, so a global
pose // 36 is a global viewpoint), the transition tables are concatenated, and every target
owns a block of rows (one per pose of its house) in the observation and target tables. With
one house everything is the plain per-house numbering.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gvdn.envs.rewards import NavigationRewards
from gvdn.errors import ConfigError
from gvdn.world.glove import embed
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import transitions
from gvdn.world.task import MAX_STEPS, Target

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


@dataclass(frozen=True)
class World:
    """The houses an experiment draws its episodes from, their targets and visual features."""

    houses: tuple[House, ...]
    targets: tuple[tuple[Target, ...], ...]
    """per house"""
    visuals: tuple[NDArray[np.float32], ...]
    """per house, ``(n_poses, dim)`` with the same ``dim`` in every house"""

    def __post_init__(self) -> None:
        if not self.houses or len(self.targets) != len(self.houses) != len(self.visuals):
            raise ConfigError("a world needs at least one house, with targets and features each")
        dims = {v.shape[1] for v in self.visuals}
        if len(dims) > 1:
            raise ConfigError(
                f"the visual features of {', '.join(h.name for h in self.houses)} differ in size "
                f"({sorted(dims)}): use features of a fixed dimension to train across houses"
            )

    @classmethod
    def one(cls, house: House, targets: Sequence[Target], visual: NDArray[np.float32]) -> World:
        """A world of one house."""
        return cls((house,), (tuple(targets),), (visual,))

    @property
    def pose_offset(self) -> NDArray[np.int64]:
        """Global pose of each house's pose 0."""
        return np.concatenate([[0], np.cumsum([h.n_poses for h in self.houses])[:-1]]).astype(np.int64)

    @property
    def n_poses(self) -> int:
        """Poses of all houses."""
        return sum(h.n_poses for h in self.houses)

    @property
    def n_viewpoints(self) -> int:
        """Viewpoints of all houses."""
        return sum(h.n_viewpoints for h in self.houses)

    def house_of_pose(self, poses: NDArray[np.integer]) -> NDArray[np.int64]:
        """The house of each global pose."""
        return np.searchsorted(self.pose_offset, poses, side="right") - 1


class EpisodeRules:
    """Targets, starts, observations, success, truncation and rewards of a world's episodes."""

    def __init__(
        self,
        world: World | House,
        targets: Sequence[Target] = (),
        visual: NDArray[np.float32] | None = None,
        rewards: NavigationRewards | None = None,
        max_steps: int = MAX_STEPS,
    ) -> None:
        if isinstance(world, House):
            if visual is None:
                raise ConfigError("EpisodeRules of one house needs its visual features")
            world = World.one(world, targets, visual)
        self.world = world
        self.houses = list(world.houses)
        self.house = self.houses[0]
        self.rewards = rewards or NavigationRewards()
        self.max_steps = max_steps
        self.pose_offset = world.pose_offset
        self.next_pose_array = np.concatenate(
            [transitions(h).next_pose + off for h, off in zip(self.houses, self.pose_offset, strict=True)]
        )
        self.next_pose: list[list[int]] = self.next_pose_array.tolist()
        self.targets: list[Target] = []
        self.target_house: list[int] = []
        self.target_sets: list[frozenset[int]] = []
        self.distance_lists: list[list[int]] = []
        self.obs: list[NDArray[np.float32]] = []
        self.house_targets: list[list[int]] = [[] for _ in self.houses]
        """per house, the global indices of its targets"""
        for h, ts in enumerate(world.targets):
            for t in ts:
                self.add_target(t, h)
        self._rewards_for: NavigationRewards | None = None
        self._reward_list: list[float] = []
        self._reward_array = np.zeros(12)
        self._arrays: tuple[NDArray, ...] | None = None

    def add_target(self, target: Target, house: int = 0) -> int:
        """Add a target of house ``house`` (its tables) and return its global index."""
        h = self.houses[house]
        visual = self.world.visuals[house]
        word = embed(target.category)
        table = np.concatenate([visual, np.broadcast_to(word, (h.n_poses, word.size))], axis=1)
        table = np.ascontiguousarray(table, dtype=np.float32)
        table.setflags(write=False)
        offset = int(self.pose_offset[house])
        self.targets.append(target)
        self.target_house.append(house)
        self.house_targets[house].append(len(self.targets) - 1)
        self.obs.append(table)
        self.target_sets.append(frozenset(offset + int(p) for p in target.poses))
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
        if self._rewards_for is not self.rewards:
            self.rewards_table()
        terminated = pose in self.target_sets[target]
        truncated = not terminated and steps >= self.max_steps
        end = TERMINATED if terminated else TRUNCATED if truncated else RUNNING
        return self._reward_list[kind + 4 * end], terminated, truncated

    # -- many robots -------------------------------------------------------------------------

    def arrays(self) -> tuple[NDArray, ...]:
        """``(is_target, distance, starts, n_starts, obs_table, row_base)`` for batched use.

        ``is_target``, ``distance`` and ``obs_table`` hold one block of rows per target (its
        house's poses); the row of (target ``t``, global pose ``p``) is ``row_base[t] + p``.
        ``starts`` are global poses.
        """
        if self._arrays is None:
            sizes = [self.houses[h].n_poses for h in self.target_house]
            block = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
            offset = self.pose_offset[self.target_house]
            row_base = block - offset
            is_target = np.zeros(sum(sizes), dtype=bool)
            for t, target in enumerate(self.targets):
                is_target[block[t] + target.poses] = True
            distance = np.concatenate([t.distance for t in self.targets]).astype(np.int32)
            longest = max(t.start_poses.size for t in self.targets)
            starts = np.zeros((len(self.targets), longest), dtype=np.int64)
            for i, t in enumerate(self.targets):
                starts[i, : t.start_poses.size] = t.start_poses + offset[i]
            n_starts = np.array([t.start_poses.size for t in self.targets], dtype=np.int64)
            # one (Σ blocks, dim) table: gathering observations is a single take
            obs_table = np.concatenate(self.obs).astype(np.float32)
            self._arrays = (is_target, distance, starts, n_starts, obs_table, row_base)
            self._is_target = is_target
            n_targets = [len(ts) for ts in self.house_targets]
            self._house_targets = np.zeros((len(self.houses), max(n_targets)), dtype=np.int64)
            for h, ts in enumerate(self.house_targets):
                self._house_targets[h, : len(ts)] = ts
            self._n_house_targets = np.array(n_targets, dtype=np.int64)
        return self._arrays

    def rows(self, targets: NDArray[np.int64], poses: NDArray[np.int64]) -> NDArray[np.int64]:
        """The table row of each (target, global pose)."""
        if len(self.houses) == 1:  # equal blocks: a multiply-add instead of a gather
            return targets * self.house.n_poses + poses
        return self.arrays()[5][targets] + poses

    def outcomes(
        self,
        kind: NDArray[np.uint8],
        targets: NDArray[np.int64],
        poses: NDArray[np.int64],
        steps: NDArray[np.int64],
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """`outcome` for arrays of robots."""
        return self.outcomes_at(kind, self.rows(targets, poses), steps)

    def outcomes_at(
        self, kind: NDArray[np.uint8], rows: NDArray[np.int64], steps: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """`outcomes` of robots at table rows ``rows`` (see `rows`)."""
        terminated = self._is_target[rows] if self._arrays is not None else self.arrays()[0][rows]
        truncated = ~terminated & (steps >= self.max_steps)
        end = terminated.view(np.uint8) + truncated.view(np.uint8) * np.uint8(2)
        return self.rewards_table().take(kind + end * np.uint8(4)), terminated, truncated

    def draw_episodes(
        self, rng: np.random.Generator, k: int, targets: NDArray[np.int64] | None = None
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The one draw of training episodes (docs/design.md §3): ``k`` (target, global start
        pose) pairs from ``rng``, a uniform target (a uniform house first when there are
        several) and a uniform start pose among its poses 1..15 actions away; ``targets`` fixes
        the targets. `BatchedNavigation` draws every robot's episodes with it, and so the single
        env (its one-robot case)."""
        if targets is None:
            targets = self.draw_targets(rng, k)
        _, _, starts, n_starts, _, _ = self.arrays()
        picks = (rng.random(k) * n_starts[targets]).astype(np.int64)
        return targets, starts[targets, picks]

    def draw_targets(self, rng: np.random.Generator, k: int) -> NDArray[np.int64]:
        """The targets of `draw_episodes` alone (a start pose given, the single env draws no
        start)."""
        if len(self.houses) == 1:
            return rng.integers(len(self.targets), size=k)
        self.arrays()
        houses = rng.integers(len(self.houses), size=k)  # a house per episode, then a target
        local = (rng.random(k) * self._n_house_targets[houses]).astype(np.int64)
        return self._house_targets[houses, local]

    def viewpoint_offset(self) -> NDArray[np.int64]:
        """Global viewpoint of each house's viewpoint 0."""
        return self.pose_offset // N_VIEWS
