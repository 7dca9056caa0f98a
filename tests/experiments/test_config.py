"""Configs: the paper's defaults per method, TOML round trip, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from gvdn.errors import ConfigError
from gvdn.experiments.config import (
    ExperimentConfig,
    build_config,
    dumps_toml,
    load_config,
    method_config,
)
from gvdn.experiments.methods import METHODS


@pytest.mark.parametrize("method", sorted(METHODS))
def test_toml_round_trip_is_exact(method: str, tmp_path: Path) -> None:
    config = method_config(method, house="house-II", seed=7, frames=12345 * 20)
    path = tmp_path / "config.toml"
    path.write_text(dumps_toml(config))
    assert load_config(path) == config


def test_paper_numbers_are_the_defaults() -> None:
    c = ExperimentConfig()
    assert (c.dqn.hidden, c.dqn.gamma, c.dqn.buffer_size) == (100, 0.9, 8000)
    assert (c.dqn.update_every_episodes, c.dqn.target_every_episodes) == (20, 200)
    assert (c.a2c.hidden, c.a2c.n_steps) == (64, 5)
    assert c.a2c.lr == 1e-3  # the one deliberate departure (paper: 5e-5), see docs/agents.md
    d = c.dialog_dqn
    assert (d.hidden, d.gamma, d.buffer_size, d.batch_size, d.lr, d.target_every_episodes) == (
        60, 0.9, 8000, 16, 1e-4, 200,
    )  # fmt: skip
    assert (c.frames, c.eval_every, c.eval_episodes) == (1_750_000, 5000, 100)
    assert (c.task.noise, c.task.max_steps, c.task.max_start_distance) == (0.1, 50, 15)
    assert (c.dialog_rewards.success, c.dialog_rewards.failure, c.dialog_rewards.per_turn) == (
        40,
        -20,
        -1,
    )
    assert c.rewards.dialog_ok == pytest.approx(4 * c.rewards.dialog_fail)


def test_file_values_are_overridden_by_flags(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('method = "nav-dqn"\nseed = 3\n[dqn]\nlr = 0.01\n')
    config = build_config(path, seed=5, house=None)
    assert (config.method, config.seed, config.dqn.lr, config.dqn.hidden) == (
        "nav-dqn",
        5,
        0.01,
        100,
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('method = "nope"\n', "unknown method"),
        ("frobnicate = 1\n", "unknown config field 'frobnicate'"),
        ('[dqn]\nlr = "fast"\n', "dqn.lr"),
        ("n_envs = 7\n", "multiple of n_envs"),
        ("frames = [\n", "malformed TOML"),
    ],
)
def test_bad_configs_are_one_line_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(path)
    assert "\n" not in str(info.value)
