"""The benchmark anyone can run: committed episode files, and any policy evaluated on them with
the field's metrics (an oracle, a random policy, a Stable-Baselines3-like model, a run)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gvdn.benchmark import (
    SPLIT_SEEDS,
    committed_episodes,
    draw_episodes,
    evaluate,
    read_episodes,
)
from gvdn.cli import main
from gvdn.world.house import House

from .conftest import DATA_DIR, requires_data


@requires_data
def test_the_committed_files_are_drawn_by_the_stated_rule(house_i: House, house_ii: House) -> None:
    for house in (house_i, house_ii):
        for split, seed in SPLIT_SEEDS.items():
            committed = committed_episodes(house.name, split)
            assert committed == draw_episodes(house, 500, seed, split)
            assert len({e.noise_seed for e in committed.episodes}) == 500


@requires_data
def test_gvdn_episodes_writes_a_file_that_reads_back(tmp_path: Path, house_i: House) -> None:
    out = tmp_path / "eps.json"
    assert main(["episodes", "--house", "house-I", "--n", "20", "--seed", "7", "--out", str(out),
                 "--data-dir", str(DATA_DIR)]) == 0  # fmt: skip
    episodes = read_episodes(out)
    assert episodes == draw_episodes(house_i, 20, 7, "custom")
    with pytest.raises(SystemExit):  # argparse: --n must be >= 1
        main(["episodes", "--house", "house-I", "--n", "0", "--out", str(out)])
    (tmp_path / "bad.json").write_text('{"format": "other"}')
    assert main(["evaluate", str(tmp_path), "--episodes", str(tmp_path / "bad.json")]) == 2


def _oracle(env_house: House, episodes: object):  # an optimal policy through the distance table
    import gymnasium as gym

    env = gym.make("gvdn/Navigation-v0", house=env_house)
    nav = env.unwrapped
    table = nav.rules.next_pose_array
    state: dict[str, object] = {}

    def policy(obs: np.ndarray) -> int:
        pose = nav._pose  # noqa: SLF001 (a test's oracle reads the true pose)
        dist = nav.targets[nav._target_index].distance  # noqa: SLF001
        return int(np.argmin(dist[table[pose]]))

    return env, policy, state


@requires_data
def test_an_oracle_succeeds_and_its_spl_is_near_one(house_i: House) -> None:
    episodes = committed_episodes("house-I", "val").episodes[:60]
    env, policy, _ = _oracle(house_i, episodes)
    out = evaluate(policy, house_i, episodes, env=env)
    records = out["episodes"]
    assert len(records) == 60
    assert sum(r["success"] for r in records) >= 57  # the noise can cost a few
    for r in records:
        assert r["path"][0] == r["start_pose"][0] and 0.0 <= r["spl"] <= float(r["success"])
        if r["success"]:
            assert r["navigation_error_m"] == 0.0 and r["oracle_success"]
    assert out["summary"]["spl"]["mean"] > 0.8
    assert out["summary"]["success"]["ci95"][0] <= out["summary"]["success"]["mean"]


@requires_data
def test_a_random_policy_and_an_sb3_like_model_are_evaluated_alike(house_i: House) -> None:
    """A random policy succeeds about as often as the docs say (6.7 %), and a model with
    ``predict`` (Stable-Baselines3's interface) gives the same records as the same callable."""
    episodes = committed_episodes("house-I", "val")

    def uniform(seed: int):  # a uniformly random policy with its own seeded generator
        rng = np.random.default_rng(seed)
        return lambda obs: int(rng.integers(5))

    out = evaluate(uniform(0), house_i, episodes)
    rate = out["summary"]["success"]["mean"]
    assert 0.03 <= rate <= 0.12  # docs/design.md §7: 6.7 % over 1000 episodes

    class Model:  # what Stable-Baselines3's BaseAlgorithm offers an evaluator
        def __init__(self) -> None:
            self.act = uniform(1)

        def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
            assert deterministic
            return np.array(self.act(obs)), None

    first = episodes.episodes[:40]
    assert evaluate(Model(), house_i, first) == evaluate(uniform(1), house_i, first)


@requires_data
def test_gvdn_evaluate_runs_a_trained_run_on_an_episode_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gvdn.experiments.config import build_config
    from gvdn.experiments.runner import train

    for method in ("nav-rbd-dqn", "gvdn-d"):
        config = build_config(method=method, house="house-I", frames=1000, eval_every=1000,
                              eval_episodes=10, data_dir=str(DATA_DIR))  # fmt: skip
        run = train(config, tmp_path / method, tensorboard=False)
        files = tmp_path / "eps.json"
        assert main(["episodes", "--house", "house-I", "--n", "15", "--out", str(files)]) == 0
        capsys.readouterr()
        assert main(["evaluate", str(run), "--episodes", str(files), "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert len(out["episodes"]) == 15 and out["summary"]["method"] == method
        dialog_turns = sum(r["dialog_turns"] for r in out["episodes"])
        assert dialog_turns > 0  # both ask: the rule trigger on the first step, the policy as it likes
        assert main(["evaluate", str(run), "--json"]) == 0  # the run's own episodes, with metrics
        own = json.loads(capsys.readouterr().out)
        assert len(own["episodes"]) == 10 and {"spl", "oracle_success"} <= set(own["summary"])


def _episode_file(tmp_path: Path, **changes: object) -> Path:
    """The committed house-I val file cut to 2 episodes, the first one's fields changed
    (``heading``/``elevation`` change its start pose; ``episodes`` the whole list)."""
    data = json.loads(committed_episodes_path("house-I_val.json").read_text())
    data["episodes"] = data["episodes"][:2]
    first = data["episodes"][0]
    for key, value in changes.items():
        if key == "episodes":
            data["episodes"] = value
        elif key in ("heading", "elevation"):
            first["start_pose"][1 if key == "heading" else 2] = value
        else:
            first[key] = value
    path = tmp_path / "eps.json"
    path.write_text(json.dumps(data))
    return path


def committed_episodes_path(name: str) -> Path:
    return Path(__file__).resolve().parents[1] / "gvdn" / "benchmark" / "episodes" / name


@pytest.mark.parametrize(("changes", "words"), [
    ({"noise_seed": -5}, "episode 0: noise_seed must be an integer 0 … 9223372036854775807, got -5"),
    ({"noise_seed": 1.9}, "noise_seed must be an integer 0 … 9223372036854775807, got 1.9"),
    ({"noise_seed": True}, "noise_seed must be an integer 0 … 9223372036854775807, got True"),
    ({"noise_seed": "3"}, "got '3'"),
    ({"heading": True}, "episode 0: heading must be an integer 0 … 11, got True"),
    ({"heading": 12}, "heading must be an integer 0 … 11, got 12"),
    ({"elevation": 0.0}, "elevation must be an integer 0 … 2, got 0.0"),
    ({"episodes": []}, "it lists no episodes"),
])  # fmt: skip
def test_a_malformed_episode_field_is_a_one_line_error(changes: dict, words: str,
                                                       tmp_path: Path) -> None:  # fmt: skip
    """Issue 46, row 11: never a traceback, never a silent conversion, never "success nan"."""
    from gvdn.errors import ConfigError

    path = _episode_file(tmp_path, **changes)
    with pytest.raises(ConfigError, match="eps.json: not an episode file") as caught:
        read_episodes(path)
    assert words in str(caught.value) and "\n" not in str(caught.value)


def test_the_committed_episode_files_still_read(tmp_path: Path) -> None:
    assert len(read_episodes(committed_episodes_path("house-I_val.json")).episodes) == 500
    assert len(read_episodes(_episode_file(tmp_path)).episodes) == 2


def test_json_output_prints_null_for_nan(capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 46, row 11: --json output is JSON (no NaN, no Infinity), whatever the numbers."""
    from gvdn.cli.common import print_json

    print_json({"success": {"mean": float("nan"), "ci95": [float("-inf"), 1.0]}, "n": 0})
    text = capsys.readouterr().out
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"not JSON: {c}")) == {
        "success": {"mean": None, "ci95": [None, 1.0]}, "n": 0}
