"""Many navigation episodes stepped together with array operations.

`BatchedNavigation` steps N robots by the rules of `EpisodeRules`; `NavigationEnv` is its
one-robot case (the same tables, the same judgement, the same draws of start poses and action
noise: `step_poses`; a test checks the two step by step, noise on), and
`gvdn.envs.vector.NavigationVectorEnv` is it in Gymnasium's vector API. Its robots may belong
to several *streams* (the seeds of a seed group, docs/design.md §11): robots ``[s·n, (s+1)·n)`` draw their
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
from gvdn.envs.rules import DIALOG_UNJUDGED, EpisodeRules, World
from gvdn.errors import ConfigError
from gvdn.world.house import House
from gvdn.world.navigation import ACTION_NOISE, N_MOVES, move_poses, step_poses
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import MAX_STEPS, Target

_RULES: list[tuple[World, NavigationRewards | None, int, EpisodeRules]] = []
"""the rules of the worlds built last (`shared_rules`), newest last"""
RULES_KEPT = 2


def shared_rules(world: World, rewards: NavigationRewards | None, max_steps: int) -> EpisodeRules:
    """The `EpisodeRules` of ``world``, built once for the batches that play it (training,
    then every evaluation: over 61 houses the tables take ~10 s and 0.8 GB to build). They are
    read only once built; the single env, which adds targets, builds its own."""
    for w, r, m, rules in _RULES:
        if w is world and r == rewards and m == max_steps:
            return rules
    rules = EpisodeRules(world, rewards=rewards, max_steps=max_steps)
    _RULES.append((world, rewards, max_steps, rules))
    del _RULES[:-RULES_KEPT]
    return rules


class BatchedNavigation:
    """``n_envs`` robots per stream, ``len(seeds)`` streams, stepped in lockstep.

    ``world`` is one house (with its ``targets`` and ``visual`` table) or a `World` of several,
    where every new episode first draws its house uniformly; poses are then global
    (`gvdn.envs.rules`)."""

    def __init__(
        self,
        world: House | World,
        targets: list[Target] | None,
        visual: NDArray[np.float32] | None,
        n_envs: int,
        *,
        noise: float = ACTION_NOISE,
        rewards: NavigationRewards | None = None,
        max_steps: int = MAX_STEPS,
        seed: int | Sequence[int] = 0,
        perception: str | Perception | None = None,
    ) -> None:
        if isinstance(world, House):
            world = World.one(world, targets or [], visual)  # type: ignore[arg-type]
        self.world = world
        self.perception = make_perception(perception)
        """what the robots see (the dialogs read it; the visual tables were built with it)"""
        self.houses = list(world.houses)
        self.house = self.houses[0]
        self.rules = shared_rules(world, rewards, max_steps)
        self.targets = self.rules.targets
        seeds = [seed] if isinstance(seed, int | np.integer) else list(seed)
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.per_stream = n_envs
        self.n_envs = n_envs * len(seeds)
        self.noise = noise
        self.max_steps = max_steps
        self.next_flat = self.rules.next_pose_array.reshape(-1)
        self.is_target_flat, self.distance, self.starts, self.n_starts, self.obs_table, _ = (
            self.rules.arrays()
        )
        self.obs_dim = int(self.obs_table.shape[1])
        self.poses = np.zeros(self.n_envs, dtype=np.int64)
        self.target_index = np.zeros(self.n_envs, dtype=np.int64)
        self.steps = np.zeros(self.n_envs, dtype=np.int64)
        self.nav_steps = np.zeros(self.n_envs, dtype=np.int64)
        self.stream = np.repeat(np.arange(len(seeds)), n_envs)
        """the stream (seed) of each robot"""
        self.episode_noise: NDArray[np.float32] | None = None
        """(robots, max_steps) uniforms of each robot's own episode (`set_episode_noise`)"""
        self.reset(np.ones(self.n_envs, dtype=bool))

    def reseed(self, seeds: Sequence[int | None]) -> None:
        """New generators, one per stream (``n_envs`` must split evenly among them); the
        episodes are not redrawn (call `reset`)."""
        if self.n_envs % len(seeds):
            raise ConfigError(f"{self.n_envs} robots do not split into {len(seeds)} streams")
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.per_stream = self.n_envs // len(seeds)
        self.stream = np.repeat(np.arange(len(seeds)), self.per_stream)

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
            rows = s * n + np.flatnonzero(part)
            self.target_index[rows], self.poses[rows] = self.rules.draw_episodes(self.rngs[s], rows.size)
        self.steps[mask] = 0
        self.nav_steps[mask] = 0

    def set_episodes(self, targets: NDArray[np.integer], poses: NDArray[np.integer]) -> None:
        """Fix every robot's episode (evaluation on a seeded set of (target, start) pairs)."""
        self.target_index[:] = targets
        self.poses[:] = poses
        self.steps[:] = 0
        self.nav_steps[:] = 0

    def set_episode_noise(self, noise_seeds: NDArray[np.integer] | None) -> None:
        """Each robot's action noise from its own episode's seed (a committed episode file's
        ``noise_seed``), not from its stream: robot ``i`` draws what ``gvdn/Navigation-v0``
        reset with ``seed=noise_seeds[i]`` draws, one float32 uniform per step from
        ``default_rng(noise_seeds[i])``, so an episode plays the same alone or among 1,100.
        Drawn here for the whole episode (``max_steps`` steps); None: the streams again."""
        if noise_seeds is None:
            self.episode_noise = None
            return
        self.episode_noise = np.stack([np.random.default_rng(int(s)).random(self.max_steps, dtype=np.float32)
                                       for s in np.asarray(noise_seeds).tolist()])  # fmt: skip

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
        if self.episode_noise is None:
            self.poses = step_poses(self.next_flat, self.poses, actions, self.rngs, self.noise, moving)
        else:  # the step's uniform of each robot's own episode stream (robots past the limit: the last)
            column = np.minimum(self.steps, self.max_steps - 1)
            ok = None if self.noise <= 0.0 else self.episode_noise[np.arange(self.n_envs), column] >= self.noise
            self.poses = move_poses(self.next_flat, self.poses, actions, ok, moving)
        self.steps += 1
        self.nav_steps += moving
        asked = (~moving).view(np.uint8)
        if dialog_success is None:
            kind = asked * np.uint8(DIALOG_UNJUDGED)
        else:
            kind = asked * (np.uint8(2) - np.asarray(dialog_success, dtype=bool).view(np.uint8))
        rows = self.rules.rows(self.target_index, self.poses)
        return self.rules.outcomes_at(kind, rows, self.steps)

    def observations(self, out: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
        """The (n_envs, obs_dim) observations: visual feature of the pose ⊕ target word."""
        if out is None:
            out = np.empty((self.n_envs, self.obs_dim), dtype=np.float32)
        rows = self.rules.rows(self.target_index, self.poses)
        # mode="clip" skips numpy's wrap-around index path: 5x faster, rows are always valid
        return np.take(self.obs_table, rows, axis=0, out=out, mode="clip")

    def optimal_distance(self) -> NDArray[np.int32]:
        """Each robot's current optimal distance to its target."""
        return self.distance[self.rules.rows(self.target_index, self.poses)]

    @property
    def house_index(self) -> NDArray[np.int64]:
        """The house each robot is in."""
        if len(self.houses) == 1:
            return np.zeros(self.n_envs, dtype=np.int64)
        return self.world.house_of_pose(self.poses)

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
