"""`gvdn/Navigation-v0` (docs/design.md §3, §8) and `BatchedNavigation`, which must follow it exactly."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from gvdn.envs import DIALOG_ACTION, NavigationEnv, NavigationRewards
from gvdn.envs.batched import BatchedNavigation
from gvdn.errors import ConfigError
from gvdn.world import generate_house
from gvdn.world.features import feature_table
from gvdn.world.glove import embed
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES, Move, transitions
from gvdn.world.paths import UNREACHABLE, shortest_path
from gvdn.world.task import choose_targets

from ..conftest import DATA_DIR

ENV_ID = "gvdn/Navigation-v0"
ISOLATED_VIEWPOINT = "2ade9ff61be94782b425dd9f04d7847d"
INFO_KEYS = {
    "pose", "target", "success", "is_success", "nav_steps", "steps", "optimal_distance",
    "dialog_turns", "dialog_success", "dialogs",
}  # fmt: skip
R = NavigationRewards()


@pytest.fixture(scope="module", params=["house-I", "house-II", "procedural-0"])
def house(request: pytest.FixtureRequest) -> House:
    """Both real houses and a procedural `House` object."""
    if request.param == "procedural-0":
        return generate_house(0)
    return request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[request.param])


def make(house: str | House, **kwargs: Any) -> gym.Env:
    """``gymnasium.make`` of the navigation env (data from the test data directory)."""
    return gym.make(ENV_ID, house=house, data_dir=str(DATA_DIR), **kwargs)


def strip(info: dict[str, Any]) -> dict[str, Any]:
    """An info without the `DialogResult` object (its transcript is compared as text)."""
    return {k: v for k, v in info.items() if k != "dialog"}


# -- Gymnasium conformance ----------------------------------------------------------------------


@pytest.mark.parametrize("dialog", ["none", "rule", "learned"])
def test_check_env(house: House, dialog: str) -> None:
    env = make(house, dialog=dialog)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning is a defect too
        check_env(env.unwrapped)
    assert env.unwrapped.action_names == MOVE_NAMES + (() if dialog == "none" else ("dialog",))
    assert env.action_space.n == len(env.unwrapped.action_names)


def test_action_names_and_invalid_actions(house_i: House) -> None:
    env = NavigationEnv(house_i)
    assert env.action_names == ("left", "right", "up", "down", "forward")
    env.reset(seed=0)
    for bad in (DIALOG_ACTION, -1, 7):
        with pytest.raises(ValueError, match="expected an action"):
            env.step(bad)
    env = NavigationEnv(house_i, dialog="learned")
    assert env.action_names[DIALOG_ACTION] == "dialog"


def test_constructor_rejects_bad_arguments(house_i: House) -> None:
    for kwargs in ({"dialog": "chat"}, {"noise": 1.0}, {"noise": -0.1}, {"max_steps": 0}):
        with pytest.raises(ConfigError):
            NavigationEnv(house_i, **kwargs)


def test_observation_is_visual_feature_and_target_word(house: House) -> None:
    env = NavigationEnv(house)
    visual = feature_table(house)
    obs, info = env.reset(seed=1)
    for _ in range(30):
        expected = np.concatenate([visual[env.pose], embed(info["target"])])
        np.testing.assert_array_equal(obs, expected)
        assert obs.dtype == np.float32
        obs, _, terminated, truncated, info = env.step(int(env.np_random.integers(5)))
        if terminated or truncated:
            obs, info = env.reset()


@pytest.mark.parametrize("perception", ["annotated", "line-of-sight"])
def test_perception_kwarg_reaches_features_and_dialogs(house_ii: House, perception: str) -> None:
    """gym.make(..., perception=...): the observation is the feature of that perception and a
    dialog's robot sees what that perception sees."""
    from gvdn.dialog.state import visible_categories

    env = gym.make(
        "gvdn/Navigation-v0", house=house_ii, dialog="rule", perception=perception, noise=0.0
    )
    assert env.unwrapped.perception.mode == perception
    visual = feature_table(house_ii, None, perception)
    obs, info = env.reset(seed=3)
    np.testing.assert_array_equal(obs[: visual.shape[1]], visual[env.unwrapped.pose])
    _, _, _, _, info = env.step(DIALOG_ACTION)
    seen = visible_categories(house_ii, env.unwrapped.pose // N_VIEWS, perception)
    said = [a.inform_slots["object"] for who, a in info["dialog"].transcript
            if who == "robot" and a.act == "inform"]  # fmt: skip
    assert said == seen[: len(said)]  # the script informs what it sees, largest box first
    with pytest.raises(ConfigError, match="unknown perception"):
        NavigationEnv(house_ii, perception="x-ray")


# -- determinism --------------------------------------------------------------------------------


def rollout(env: gym.Env, seed: int, n_steps: int = 300) -> list[Any]:
    """Observations, rewards, flags and infos of ``n_steps`` seeded random steps with resets."""
    actions = np.random.default_rng(99).integers(env.action_space.n, size=n_steps).tolist()
    obs, info = env.reset(seed=seed)
    out: list[Any] = [(obs.tobytes(), strip(info))]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs.tobytes(), reward, terminated, truncated, strip(info)))
        if terminated or truncated:
            obs, info = env.reset()
            out.append((obs.tobytes(), strip(info)))
    return out


@pytest.mark.parametrize("dialog", ["none", "learned"])
def test_same_seed_same_episode(house: House, dialog: str) -> None:
    first = rollout(make(house, dialog=dialog), seed=7)
    assert rollout(make(house, dialog=dialog), seed=7) == first
    assert rollout(make(house, dialog=dialog), seed=8) != first


def test_constructor_seed_seeds_the_first_reset(house_i: House) -> None:
    a = NavigationEnv(house_i, seed=3)
    b = NavigationEnv(house_i)
    assert strip(a.reset()[1]) == strip(b.reset(seed=3)[1])


def test_pickled_env_continues_identically(house: House) -> None:
    env = make(house)
    rollout(env, seed=5, n_steps=20)
    clone = pickle.loads(pickle.dumps(env))
    actions = np.random.default_rng(1).integers(5, size=200).tolist()
    for a in actions:
        got, want = clone.step(a), env.step(a)
        assert got[0].tobytes() == want[0].tobytes() and got[1:] == want[1:]
        if got[2] or got[3]:
            assert strip(clone.reset()[1]) == strip(env.reset()[1])


# -- reset options ------------------------------------------------------------------------------


def test_reset_options_fix_target_and_start(house: House) -> None:
    env = NavigationEnv(house)
    target = env.targets[-1]
    pose = int(target.start_poses[0])
    vp = house.viewpoints[pose // N_VIEWS].id
    start = (vp, pose % 12, pose % N_VIEWS // 12)
    _, info = env.reset(seed=0, options={"target": target.category, "start_pose": start})
    assert info["pose"] == start and info["target"] == target.category
    assert info["optimal_distance"] == target.distance[pose]
    assert not info["success"] and info["steps"] == info["nav_steps"] == 0
    _, info2 = env.reset(options={"target": target.category, "start_pose": pose})
    assert info2["pose"] == start


def test_any_single_instance_category_can_be_the_target(house_i: House) -> None:
    assert "fan" not in [t.category for t in choose_targets(house_i)]
    env = NavigationEnv(house_i)
    obs, info = env.reset(seed=0, options={"target": "fan"})
    assert info["target"] == "fan"
    np.testing.assert_array_equal(obs[-50:], embed("fan"))
    assert 1 <= info["optimal_distance"] <= 15


@pytest.mark.parametrize(
    "options",
    [
        {"start_pose": ("no-such-viewpoint", 0, 1)},
        {"start_pose": ("VP", 12, 1)},
        {"start_pose": ("VP", 0, 3)},
        {"start_pose": 10**6},
        {"start_pose": "nonsense"},
        {"target": "unicorn"},
    ],
)
def test_bad_reset_options_are_config_errors(house_i: House, options: dict[str, Any]) -> None:
    if isinstance(options.get("start_pose"), tuple) and options["start_pose"][0] == "VP":
        options = {"start_pose": (house_i.viewpoints[0].id, *options["start_pose"][1:])}
    with pytest.raises(ConfigError):
        NavigationEnv(house_i).reset(seed=0, options=options)


def staying_action(house: House, pose: int) -> int | None:
    """An action that keeps the robot at ``pose`` (up at +30°, down at −30°, blocked forward)."""
    row = transitions(house).next_pose[pose]
    return next((a for a in range(5) if row[a] == pose), None)


def test_start_at_a_target_pose_success_is_judged_after_each_step(house: House) -> None:
    """Any pose is a valid start: a step that stays on a target pose ends the episode."""
    env = NavigationEnv(house, noise=0.0)
    nxt = transitions(house).next_pose
    checked_stay = checked_leave = False
    for target in env.targets:
        targets = set(target.poses.tolist())
        for pose in target.poses.tolist():
            _, info = env.reset(seed=0, options={"target": target.category, "start_pose": pose})
            assert not info["success"] and info["optimal_distance"] == 0
            stay = staying_action(house, pose)
            if stay is not None:
                _, reward, terminated, truncated, info = env.step(stay)
                assert terminated and not truncated and info["success"] and info["is_success"]
                assert reward == pytest.approx(R.step + R.success)
                checked_stay = True
            leave = next((a for a in range(5) if nxt[pose, a] not in targets), None)
            if leave is not None:
                env.reset(seed=0, options={"target": target.category, "start_pose": pose})
                _, reward, terminated, _, info = env.step(leave)
                assert not terminated and not info["success"] and reward == pytest.approx(R.step)
                checked_leave = True
    assert checked_leave
    if house.name != "procedural-0":  # the real houses have target poses at ±30°
        assert checked_stay


def test_dialog_at_a_target_pose_succeeds(house_i: House) -> None:
    """A dialog activation is a step too: from a target pose it ends the episode in success."""
    env = NavigationEnv(house_i, dialog="learned", noise=0.0)
    target = env.targets[0]
    env.reset(seed=0, options={"target": target.category, "start_pose": int(target.poses[0])})
    _, reward, terminated, _, info = env.step(DIALOG_ACTION)
    assert terminated and info["success"] and info["nav_steps"] == 0 and info["dialogs"] == 1
    dialog_reward = R.dialog_ok if info["dialog_success"] else R.dialog_fail
    assert reward == pytest.approx(dialog_reward + R.success)


# -- rewards and truncation ---------------------------------------------------------------------


def test_following_a_shortest_path_succeeds(house: House) -> None:
    env = NavigationEnv(house, noise=0.0)
    table = transitions(house)
    for target in env.targets:
        start = int(target.start_poses[-1])
        path = shortest_path(table, target.distance, start)
        _, info = env.reset(seed=0, options={"target": target.category, "start_pose": start})
        rewards = []
        for i, a in enumerate(path):
            _, reward, terminated, truncated, info = env.step(a)
            rewards.append(reward)
            assert info["optimal_distance"] == len(path) - i - 1
            assert terminated == (i == len(path) - 1) and not truncated
        assert rewards[:-1] == [R.step] * (len(path) - 1)
        assert rewards[-1] == pytest.approx(R.step + R.success)
        assert info["success"] and info["is_success"] and info["nav_steps"] == len(path)


def test_truncation_after_fifty_steps_costs_five(house_ii: House) -> None:
    """From the isolated viewpoint the target is unreachable: 50 steps, then −5."""
    env = NavigationEnv(house_ii, noise=0.0)
    _, info = env.reset(seed=0, options={"start_pose": (ISOLATED_VIEWPOINT, 0, 1)})
    assert info["optimal_distance"] == UNREACHABLE
    for step in range(1, 51):
        _, reward, terminated, truncated, info = env.step(int(Move.LEFT))
        assert not terminated and truncated == (step == 50)
        assert reward == pytest.approx(R.step + (R.failure if step == 50 else 0.0))
        assert info["steps"] == info["nav_steps"] == step
    assert not info["success"]


def test_rewards_and_time_limit_are_configurable(house_ii: House) -> None:
    rewards = NavigationRewards(success=1.0, failure=-2.0, step=-0.5)
    env = NavigationEnv(house_ii, noise=0.0, rewards=rewards, max_steps=7)
    env.reset(seed=0, options={"start_pose": (ISOLATED_VIEWPOINT, 0, 1)})
    got = [env.step(int(Move.FORWARD))[1:4] for _ in range(7)]
    assert got == [(-0.5, False, False)] * 6 + [(-2.5, False, True)]


def test_failed_actions_still_cost_a_step(house_i: House) -> None:
    """Default noise 0.1: ≈10 % of `left`s leave the pose unchanged, each costs r_nav."""
    env = NavigationEnv(house_i)
    assert env.noise == 0.1
    _, info = env.reset(seed=0)
    stays = n = 0
    for _ in range(5000):
        before = info["pose"]
        _, reward, terminated, truncated, info = env.step(int(Move.LEFT))
        stays += info["pose"] == before
        n += 1
        assert reward == pytest.approx(
            R.step + (R.success if terminated else 0) + (R.failure if truncated else 0)
        )
        if terminated or truncated:
            _, info = env.reset()
    assert abs(stays / n - 0.1) < 0.02


def test_info_keys(house: House) -> None:
    env = make(house, dialog="learned")
    target = env.unwrapped.targets[0]
    far = int(target.start_poses[target.distance[target.start_poses] >= 3][0])
    _, info = env.reset(seed=0, options={"target": target.category, "start_pose": far})
    assert set(info) >= INFO_KEYS
    vp, h, e = info["pose"]
    assert vp in house.viewpoint_index and 0 <= h < 12 and 0 <= e < 3
    _, _, _, _, info = env.step(int(Move.RIGHT))
    assert set(info) >= INFO_KEYS and info["nav_steps"] == info["steps"] == 1
    _, _, _, _, info = env.step(DIALOG_ACTION)
    assert set(info) >= INFO_KEYS and {"commands", "transcript"} <= set(info)
    assert info["nav_steps"] == 1 and info["steps"] == 2 and info["dialogs"] == 1


# -- vectorised ---------------------------------------------------------------------------------


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_with_two_envs(house_i: House, mode: str) -> None:
    envs = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode=mode, house="house-I", data_dir=str(DATA_DIR)
    )
    try:
        obs, _ = envs.reset(seed=0)
        assert obs.shape == (2, *envs.single_observation_space.shape)
        done = 0
        for _ in range(120):
            obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
            assert obs.shape[0] == reward.shape[0] == 2
            done += int((terminated | truncated).sum())
        assert done >= 2  # both envs ended at least one episode (50-step limit) and went on
    finally:
        envs.close()


# -- BatchedNavigation follows NavigationEnv exactly --------------------------------------------


def fixed_episodes(house: House, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Targets and starts: mostly sampled start poses, some arbitrary poses (targets included)."""
    targets = choose_targets(house)
    t = rng.integers(len(targets), size=n)
    poses = np.array([rng.choice(targets[i].start_poses) for i in t])
    arbitrary = rng.random(n) < 0.25
    poses[arbitrary] = rng.integers(house.n_poses, size=int(arbitrary.sum()))
    on_target = rng.random(n) < 0.1
    poses[on_target] = [rng.choice(targets[i].poses) for i in t[on_target]]
    return t, poses


@pytest.mark.parametrize("dialog", ["none", "rule", "learned"])
def test_batched_equals_env_step_by_step(house: House, dialog: str) -> None:
    """Noise on: env ``i`` (seed ``i``) is robot ``i`` of a batch with a stream per robot, seeded
    ``i`` (the single env is the batch's one-robot case). A learned-mode dialog draws its random
    acts from the env's generator, which the bare batch does not play, so that mode runs without
    noise here (`test_vector_env` compares the vector env, which plays them, with noise on)."""
    n, rng = 24, np.random.default_rng(4)
    noise = 0.0 if dialog == "learned" else 0.1
    envs = [NavigationEnv(house, noise=noise, dialog=dialog) for _ in range(n)]
    batch = BatchedNavigation(house, envs[0].targets, feature_table(house), 1, noise=noise,
                              seed=list(range(n)))  # fmt: skip
    batch.reseed(list(range(n)))  # fresh generators: the constructor drew episodes from them
    target_index, poses = fixed_episodes(house, n, rng)
    batch.set_episodes(target_index, poses)
    for i, env in enumerate(envs):
        category = envs[0].targets[target_index[i]].category
        env.reset(seed=i, options={"target": category, "start_pose": int(poses[i])})
    alive = np.ones(n, dtype=bool)
    n_actions = envs[0].action_space.n
    for _ in range(55):
        actions = rng.integers(n_actions, size=n)
        results = [
            env.step(int(a)) if alive[i] else None
            for i, (env, a) in enumerate(zip(envs, actions, strict=True))
        ]
        asked = np.array([r is not None and r[4]["dialog_success"] for r in results])
        rewards, terminated, truncated = batch.step(actions, asked if dialog != "none" else None)
        obs = batch.observations()
        distance = batch.optimal_distance()
        for i in np.flatnonzero(alive):
            o, reward, term, trunc, info = results[i]
            assert batch.poses[i] == envs[i].pose
            assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc)
            np.testing.assert_array_equal(obs[i], o)
            assert distance[i] == info["optimal_distance"]
            assert (batch.steps[i], batch.nav_steps[i]) == (info["steps"], info["nav_steps"])
        alive &= ~(terminated | truncated)
    assert not alive.any()


def test_batched_reset_only_touches_the_masked_envs(house_ii: House) -> None:
    targets = choose_targets(house_ii)
    batch = BatchedNavigation(house_ii, targets, feature_table(house_ii), 4096, seed=0)
    starts = [set(t.start_poses.tolist()) for t in targets]
    assert all(int(p) in starts[t] for p, t in zip(batch.poses, batch.target_index, strict=True))
    assert set(np.unique(batch.target_index).tolist()) == set(range(len(targets)))
    for _ in range(3):
        batch.step(np.zeros(4096, dtype=np.int64))
    mask = np.zeros(4096, dtype=bool)
    mask[::3] = True
    before = (batch.poses.copy(), batch.target_index.copy(), batch.steps.copy())
    batch.reset(mask)
    np.testing.assert_array_equal(batch.poses[~mask], before[0][~mask])
    np.testing.assert_array_equal(batch.target_index[~mask], before[1][~mask])
    assert (batch.steps[~mask] == 3).all() and (batch.steps[mask] == 0).all()
    assert (batch.nav_steps[mask] == 0).all()
    for p, t in zip(batch.poses[mask], batch.target_index[mask], strict=True):
        assert int(p) in starts[t]


def test_batched_start_distribution_matches_the_env(house_ii: House) -> None:
    targets = choose_targets(house_ii)
    batch = BatchedNavigation(house_ii, targets, feature_table(house_ii), 65536, seed=0)
    expected = np.mean([t.mean_optimal_distance for t in targets])
    assert abs(batch.optimal_distance().mean() - expected) < 0.1
    counts = np.bincount(batch.target_index, minlength=len(targets))
    assert counts.min() > 0.9 * 65536 / len(targets)


def test_batched_noise_and_dialog_steps(house_i: House) -> None:
    """Noise 0.1 makes ≈10 % of moves fail; a dialog activation never moves the robot."""
    targets = choose_targets(house_i)
    n = 50_000
    batch = BatchedNavigation(house_i, targets, feature_table(house_i), n, seed=0)
    poses = batch.poses.copy()
    batch.step(np.full(n, int(Move.LEFT)))
    assert abs((batch.poses == poses).mean() - 0.1) < 0.01
    poses = batch.poses.copy()
    ok = np.arange(n) % 2 == 0
    rewards, _, _ = batch.step(np.full(n, DIALOG_ACTION), ok)
    np.testing.assert_array_equal(batch.poses, poses)
    done = batch.is_target_flat[batch.target_index * house_i.n_poses + batch.poses]
    np.testing.assert_allclose(rewards[ok & ~done], R.dialog_ok)
    np.testing.assert_allclose(rewards[~ok & ~done], R.dialog_fail)


# -- the benchmark command ----------------------------------------------------------------------


def test_bench_json_has_the_documented_shape(data_dir: Path) -> None:
    """`gvdn bench --json` (tiny measurements, in a subprocess: it pins itself to one core)."""
    cmd = [sys.executable, "-m", "gvdn", "bench", "--json", "--seconds", "0.01"]
    cmd += ["--house", "house-I", "--n-envs", "1", "8", "--data-dir", str(data_dir)]
    out = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    assert set(out) == {"house", "single_env_steps_per_s", "batched", "commit"} and out["house"] == "house-I"
    assert out["single_env_steps_per_s"] > 0
    assert [b["n_envs"] for b in out["batched"]] == [1, 8]
    for b in out["batched"]:
        assert set(b) == {"n_envs", "steps_per_s", "with_features_steps_per_s"}
        assert b["steps_per_s"] > 0 and b["with_features_steps_per_s"] > 0


def test_default_observation_has_the_same_size_in_every_house(
    house_i: House, house_ii: House
) -> None:
    """The default (scene) features have no per-house vocabulary: 144 + 50 floats anywhere."""
    sizes = {
        NavigationEnv(h).observation_space.shape for h in (house_i, house_ii, generate_house(4))
    }
    assert sizes == {(144 + 50,)}
