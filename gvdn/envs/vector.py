"""`gvdn/Navigation-v0` as a Gymnasium vector env: the batched simulator behind Gymnasium's API.

``gymnasium.make_vec("gvdn/Navigation-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds a `NavigationVectorEnv`: N robots of one `BatchedNavigation`, stepped with one array
operation, where ``SyncVectorEnv`` would loop over N `NavigationEnv` objects. Each robot follows
the single env's rules exactly (the single env is the batch's one-robot case, docs/design.md
§14; a test compares the two step by step with noise on, dialogs included).

* **Autoreset**: ``AutoresetMode.SAME_STEP`` by default (``autoreset_mode=`` picks
  ``NEXT_STEP`` or ``DISABLED``; ``metadata["autoreset_mode"]`` says which). With SAME_STEP a
  robot whose episode ended is reset in the same ``step``: the returned observation is its new
  episode's first, the last one is ``info["final_obs"][i]`` and the last step's info
  ``info["final_info"]`` (masks ``_final_obs`` / ``_final_info``), as ``SyncVectorEnv`` does.
* **Info**: a dict of arrays, one entry per robot, each key with its ``_key`` mask: ``pose``
  (the pose integer), ``target`` (the category), ``success``, ``is_success``, ``nav_steps``,
  ``steps``, ``optimal_distance``, ``dialog_turns``, ``dialog_success`` (this step's dialog),
  ``dialogs``; after dialog steps also ``commands`` (masked to the robots that talked).
* **Seeding**: ``reset(seed=s)`` with an int seeds one generator for all robots (the fast
  way); with a list of ``num_envs`` ints robot ``i`` gets a generator of its own, seeded
  ``s[i]``, and then plays exactly the episodes, noise and dialogs of a `NavigationEnv` reset
  with ``seed=s[i]`` (which is what ``SyncVectorEnv`` of single envs does with a list).
* **Dialogs**: ``dialog`` none | rule | learned and ``dialog_policy`` as in the single env; a
  dialog step plays the dialog of each robot that asked with the single env's function
  (`play_dialog`), drawing from that robot's generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.navigation_env import NavigationEnv, play_dialog
from gvdn.envs.rules import World
from gvdn.errors import ConfigError
from gvdn.world.navigation import DIALOG_ACTION, N_MOVES


class NavigationVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` robots of `gvdn/Navigation-v0` in one batch (module docstring).

    Takes every argument of `NavigationEnv` (``house``, ``dialog``, ``dialog_policy``,
    ``visual``, ``perception``, ``noise``, ``targets``, ``rewards``, ``dialog_rewards``,
    ``operator``, ``max_steps``, ``max_start_distance``, ``data_dir``, ``seed``) plus
    ``num_envs`` and ``autoreset_mode``.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        seed: int | None = None,
        **kwargs: Any,
    ) -> None:
        if int(num_envs) < 1:
            raise ConfigError(f"num_envs must be >= 1, got {num_envs}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.single = NavigationEnv(**kwargs)
        """one single env: its validated arguments, tables and spaces (never stepped)"""
        s = self.single
        self.num_envs = int(num_envs)
        self.house = s.house
        self.dialog_mode = s.dialog_mode
        self.dialog_policy = s.dialog_policy
        self.targets = s.targets
        self.action_names = s.action_names
        self.single_observation_space = s.observation_space
        self.single_action_space = s.action_space
        self.observation_space = batch_space(s.observation_space, self.num_envs)
        self.action_space = batch_space(s.action_space, self.num_envs)
        self.batch = BatchedNavigation(
            World.one(s.house, s.targets, s._visual), None, None, self.num_envs, noise=s.noise,
            rewards=s.rewards, max_steps=s.max_steps, seed=0, perception=s.perception,
        )  # fmt: skip
        self._initial_seed = seed
        self._target_names = np.array([t.category for t in self.targets], dtype=object)
        self._all = np.ones(self.num_envs, dtype=bool)
        self._all.setflags(write=False)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._dialogs = np.zeros(self.num_envs, dtype=np.int64)
        self._success = np.zeros(self.num_envs, dtype=bool)
        self._needs_reset = True

    # -- seeding -----------------------------------------------------------------------------

    def _seed(self, seed: int | list[int] | None) -> None:
        """One generator for all robots (an int or None) or one per robot (a list)."""
        if seed is None or isinstance(seed, int | np.integer):
            self.batch.reseed([None if seed is None else int(seed)])
            self._np_random = self.batch.rngs[0]
            return
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ConfigError(f"reset(seed=...) takes an int or {self.num_envs} seeds, got {len(seeds)}")
        self.batch.reseed(seeds)
        self._np_random = self.batch.rngs[0]

    # -- Gymnasium API -----------------------------------------------------------------------

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """New episodes for every robot (``options={"reset_mask": mask}``: only those, the
        DISABLED autoreset mode's way); ``seed``: see the module docstring."""
        if seed is None and self._initial_seed is not None:
            seed, self._initial_seed = self._initial_seed, None
        if seed is not None or self._needs_reset:
            self._seed(seed)
            self._needs_reset = False
        mask = self._all.copy()
        if options and options.get("reset_mask") is not None:
            mask = np.asarray(options["reset_mask"], dtype=bool)
        self.batch.reset(mask)
        self._dialogs[mask] = 0
        self._success[mask] = False
        self._autoreset[mask] = False
        zeros = np.zeros(self.num_envs, dtype=np.int64)
        return self.batch.observations(), self._info(zeros, np.zeros(self.num_envs, dtype=bool))

    def step(
        self, actions: Any
    ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """One central decision of every robot (its dialog first when it asked); see the module
        docstring for the autoreset."""
        actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)
        n_actions = len(self.action_names)
        if ((actions < 0) | (actions >= n_actions)).any():
            bad = actions[(actions < 0) | (actions >= n_actions)][0]
            raise ValueError(f"expected actions in [0, {n_actions}), got {bad}")
        b = self.batch
        if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise RuntimeError("autoreset is disabled: reset(options={'reset_mask': ...}) the robots "
                               "whose episode ended before stepping them")  # fmt: skip
        restart = None
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset.any():
            restart = self._autoreset.copy()  # this step is their reset: they stand still
            self._reset_rows(restart)
            if b.per_stream == 1:  # a generator per robot: theirs draws no noise this step
                held = {int(s): b.rngs[int(s)].bit_generator.state for s in b.stream[restart]}
        asked = actions == DIALOG_ACTION
        if restart is not None:
            asked &= ~restart
            actions = np.where(restart, DIALOG_ACTION, actions)
        dialog_success = np.zeros(self.num_envs, dtype=bool)
        turns = np.zeros(self.num_envs, dtype=np.int64)
        commands: dict[int, list[str]] = {}
        if asked.any():
            for r in np.flatnonzero(asked).tolist():
                result = play_dialog(self.single, int(b.target_index[r]), int(b.poses[r]),
                                     self.dialog_policy, b.rngs[int(b.stream[r])])  # fmt: skip
                dialog_success[r], turns[r] = result.success, result.turns
                commands[r] = list(result.commands)
            self._dialogs += asked
        rewards, terminated, truncated = b.step(actions, dialog_success if asked.any() else None)
        self._success = terminated.copy()
        info = self._info(turns, dialog_success)
        if commands:
            info["commands"] = np.full(self.num_envs, None, dtype=object)
            for r, c in commands.items():
                info["commands"][r] = c
            info["_commands"] = asked
        if restart is not None:  # NEXT_STEP: this step was their reset
            if b.per_stream == 1:
                for s, state in held.items():
                    b.rngs[s].bit_generator.state = state
            b.steps[restart], b.nav_steps[restart] = 0, 0
            rewards[restart], terminated[restart], truncated[restart] = 0.0, False, False
            self._success[restart] = False
            for key in ("success", "is_success"):
                info[key][restart] = False
            for key in ("nav_steps", "steps"):
                info[key][restart] = 0
        done = terminated | truncated
        obs = b.observations()
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for r in np.flatnonzero(done).tolist():
                final_obs[r] = obs[r].copy()
            info["final_info"] = {k: v.copy() for k, v in info.items()}
            info["_final_info"] = done
            info["final_obs"], info["_final_obs"] = final_obs, done
            self._reset_rows(done)
            obs = b.observations(obs)
            for key in ("success", "is_success", "dialog_success"):
                info[key] = info[key] & ~done
            for key in ("nav_steps", "steps", "dialogs", "dialog_turns"):
                info[key] = np.where(done, 0, info[key])
            self._fill_pose_info(info, done)
        elif self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = done
        elif self.autoreset_mode == AutoresetMode.DISABLED:
            self._autoreset = done
        return obs, rewards, terminated, truncated, info

    def _reset_rows(self, mask: NDArray[np.bool_]) -> None:
        self.batch.reset(mask)
        self._dialogs[mask] = 0
        self._success[mask] = False

    def _fill_pose_info(self, info: dict[str, Any], mask: NDArray[np.bool_]) -> None:
        b = self.batch
        info["pose"] = np.where(mask, b.poses, info["pose"])
        info["target"] = np.where(mask, self._target_names[b.target_index], info["target"])
        info["optimal_distance"] = np.where(mask, b.optimal_distance(), info["optimal_distance"])

    def _info(self, turns: NDArray[np.int64], dialog_success: NDArray[np.bool_]) -> dict[str, Any]:
        b = self.batch
        values: dict[str, Any] = {
            "pose": b.poses.copy(),
            "target": self._target_names[b.target_index],
            "success": self._success.copy(),
            "is_success": self._success.copy(),
            "nav_steps": b.nav_steps.copy(),
            "steps": b.steps.copy(),
            "optimal_distance": b.optimal_distance().astype(np.int64),
            "dialog_turns": turns,
            "dialog_success": dialog_success,
            "dialogs": self._dialogs.copy(),
        }
        info: dict[str, Any] = {}
        for key, value in values.items():
            info[key], info["_" + key] = value, self._all
        return info

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release."""

    @property
    def n_moves(self) -> int:
        """The locomotive actions (the dialog action, when there is one, is the next)."""
        return N_MOVES
