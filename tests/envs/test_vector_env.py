"""`NavigationVectorEnv`: `gvdn/Navigation-v0`'s vector entry point (docs/design.md §14).

The strongest check: with one seed per robot the vector env plays, step for step and with
noise on, exactly what ``SyncVectorEnv`` of single envs plays (same autoreset mode, same
seeds), dialogs included; with one generator for all robots (the fast way) it plays other
episodes from the same distributions, so random-policy success agrees statistically.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

from gvdn.envs import NavigationVectorEnv
from gvdn.errors import ConfigError

from ..conftest import DATA_DIR

ENV_ID = "gvdn/Navigation-v0"
NUMERIC_KEYS = (
    "success", "is_success", "nav_steps", "steps", "optimal_distance", "dialog_turns",
    "dialog_success", "dialogs",
)  # fmt: skip


def vec(num_envs: int, **kwargs: Any) -> gym.vector.VectorEnv:
    kwargs.setdefault("house", "procedural-2")
    return gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


class NumericInfo(gym.Wrapper):
    """The single env's info without its after-dialog keys (``believed_room`` is None or an
    int, which ``SyncVectorEnv`` cannot batch)."""

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return obs, {k: info[k] for k in (*NUMERIC_KEYS, "target")}

    def step(self, action: Any) -> tuple[Any, ...]:
        *out, info = self.env.step(action)
        return (*out, {k: info[k] for k in (*NUMERIC_KEYS, "target")})


def sync(num_envs: int, mode: AutoresetMode, **kwargs: Any) -> gym.vector.SyncVectorEnv:
    kwargs.setdefault("house", "procedural-2")
    return gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="sync", wrappers=[NumericInfo],
                        vector_kwargs={"autoreset_mode": mode}, **kwargs)  # fmt: skip


def test_make_vec_builds_the_vector_env_with_gymnasiums_spaces() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. a missing autoreset_mode in the metadata
        envs = vec(8)
    assert isinstance(envs.unwrapped, NavigationVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert envs.num_envs == 8
    assert envs.single_action_space == gym.spaces.Discrete(5)
    assert envs.action_space == gym.vector.utils.batch_space(envs.single_action_space, 8)
    assert envs.observation_space.shape == (8, *envs.single_observation_space.shape)
    obs, info = envs.reset(seed=0)
    assert obs in envs.observation_space and obs.dtype == np.float32
    for key in (*NUMERIC_KEYS, "pose", "target"):
        assert info[key].shape == (8,) and info["_" + key].all()
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert obs in envs.observation_space
    assert reward.shape == terminated.shape == truncated.shape == (8,)
    assert terminated.dtype == truncated.dtype == np.bool_
    with pytest.raises(ValueError, match="expected actions"):
        envs.step(np.full(8, 5))
    assert vec(2, dialog="rule").single_action_space == gym.spaces.Discrete(6)
    with pytest.raises(ConfigError):
        vec(0)


def test_the_default_vectorization_is_the_vector_entry_point() -> None:
    assert isinstance(gym.make_vec(ENV_ID, num_envs=2, house="procedural-2").unwrapped, NavigationVectorEnv)


def test_same_seed_same_run_and_seeding_continues() -> None:
    a, b = vec(16), vec(16)
    runs = []
    for envs in (a, b):
        obs, _ = envs.reset(seed=5)
        envs.action_space.seed(1)
        steps = [obs]
        for _ in range(60):
            steps.append(envs.step(envs.action_space.sample())[0])
        runs.append(steps)
    assert data_equivalence(runs[0], runs[1], exact=True)
    first, _ = a.reset(seed=5)
    again, _ = a.reset()
    assert data_equivalence(first, runs[0][0], exact=True) and not np.array_equal(first, again)


def _compare(mode: AutoresetMode, n: int, steps: int, **kwargs: Any) -> int:
    """Step ``SyncVectorEnv`` of single envs and the vector env side by side, seeded alike per
    robot, with the same random actions; return how many episodes ended."""
    ours, theirs = vec(n, autoreset_mode=mode, **kwargs), sync(n, mode, **kwargs)
    seeds = list(range(100, 100 + n))
    out = [ours.reset(seed=seeds), theirs.reset(seed=seeds)]
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(steps):
        assert data_equivalence(out[0][0], out[1][0], exact=True)
        for key in NUMERIC_KEYS:
            np.testing.assert_array_equal(out[0][-1][key], out[1][-1][key], err_msg=key)
        np.testing.assert_array_equal(out[0][-1]["target"], out[1][-1]["target"])
        actions = rng.integers(ours.single_action_space.n, size=n)
        out = [ours.step(actions), theirs.step(actions)]
        for i in range(1, 4):
            np.testing.assert_array_equal(out[0][i], out[1][i])
        done = out[0][2] | out[0][3]
        ended += int(done.sum())
        if mode == AutoresetMode.SAME_STEP and done.any():
            for r in np.flatnonzero(done):
                np.testing.assert_array_equal(out[0][-1]["final_obs"][r], out[1][-1]["final_obs"][r])
            np.testing.assert_array_equal(out[0][-1]["_final_obs"], out[1][-1]["_final_obs"])
    return ended


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP])
def test_equals_sync_vector_env_of_single_envs_step_by_step_with_noise(mode: AutoresetMode) -> None:
    assert _compare(mode, n=6, steps=160) >= 12  # many episodes ended and restarted


@pytest.mark.parametrize("dialog", ["rule", "learned"])
def test_equals_sync_vector_env_with_dialogs(dialog: str) -> None:
    assert _compare(AutoresetMode.SAME_STEP, n=4, steps=120, dialog=dialog) >= 4


def test_disabled_autoreset_resets_by_mask() -> None:
    envs = vec(4, autoreset_mode=AutoresetMode.DISABLED, max_steps=3)
    envs.reset(seed=0)
    for _ in range(3):
        _, _, terminated, truncated, _ = envs.step(np.zeros(4, dtype=np.int64))
    done = terminated | truncated
    assert done.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(np.zeros(4, dtype=np.int64))
    _, info = envs.reset(options={"reset_mask": done})
    assert (info["steps"] == 0).all()
    envs.step(np.zeros(4, dtype=np.int64))


def test_random_policy_success_matches_sync_vector_env() -> None:
    """One generator for all robots: other episodes than SyncVectorEnv's, the same success rate
    of a uniformly random policy (two-proportion z-test, |z| < 4)."""
    n, steps = 64, 400

    def rate(envs: gym.vector.VectorEnv, seed: Any) -> tuple[int, int]:
        envs.reset(seed=seed)
        envs.action_space.seed(3)
        wins = episodes = 0
        for _ in range(steps):
            _, _, terminated, truncated, _ = envs.step(envs.action_space.sample())
            wins += int(terminated.sum())
            episodes += int((terminated | truncated).sum())
        return wins, episodes

    w1, n1 = rate(vec(n, house="house-I", data_dir=str(DATA_DIR)), 7)
    w2, n2 = rate(sync(n, AutoresetMode.SAME_STEP, house="house-I", data_dir=str(DATA_DIR)), 7)
    p1, p2, p = w1 / n1, w2 / n2, (w1 + w2) / (n1 + n2)
    z = (p1 - p2) / math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2))
    assert n1 > 300 and n2 > 300 and abs(z) < 4, (p1, p2, z)
