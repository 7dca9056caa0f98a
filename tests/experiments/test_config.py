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
from gvdn.experiments.cross_house import load_spec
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


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("seed = -5\n", "seed"),
        ("eval_seed = -1\n", "eval_seed"),
        ("[task]\nnoise = 2.0\n", "task.noise"),
        ("[task]\nnoise = -1\n", "task.noise"),
        ("[task]\nmax_steps = 0\n", "task.max_steps"),
        ("[task]\nmax_start_distance = 0\n", "task.max_start_distance"),
        ("[task.perception]\nrange_m = 0\n", "task.perception.range_m"),
        ("[dqn]\nlr = -1\n", "dqn.lr"),
        ("[dqn]\nhidden = 0\n", "dqn.hidden"),
        ("[dqn]\ngamma = 5\n", "dqn.gamma"),
        ("[dqn]\nbatch_size = 0\n", "dqn.batch_size"),
        ("[dqn]\nbuffer_size = -10\n", "dqn.buffer_size"),
        ("[dqn]\nlr = nan\n", "dqn.lr"),
        ("[dialog_dqn]\neps_end = 1.5\n", "dialog_dqn.eps_end"),
        ("[a2c]\nn_steps = 0\n", "a2c.n_steps"),
        ("[a2c]\nentropy_coef = -0.1\n", "a2c.entropy_coef"),
        ("[operator]\nmax_turns = 0\n", "operator.max_turns"),
        ("[rewards]\nstep = inf\n", "rewards.step"),
        ("[dialog_rewards]\nsuccess = nan\n", "dialog_rewards.success"),
        ("[trigger]\nmax_dialogs = -1\n", "trigger.max_dialogs"),
        ("[rule_dialog]\nmax_informs = -2\n", "rule_dialog.max_informs"),
    ],
)
def test_out_of_range_fields_are_one_line_errors_naming_the_key(
    tmp_path: Path, text: str, key: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert message.startswith(f"{key} must be ") and "got" in message and "\n" not in message


def test_gvdn_train_refuses_an_out_of_range_seed_or_field(tmp_path: Path, capsys) -> None:
    from gvdn.cli import main

    out = tmp_path / "run"
    assert main(["train", "--method", "nav-dqn", "--seed", "-5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"gvdn train: error: seed must be in [0, {2**63 - 1}], got -5"
    path = tmp_path / "c.toml"
    path.write_text("[task]\nnoise = 2.0\n")
    assert main(["train", "--config", str(path), "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip() == (
        "gvdn train: error: task.noise must be in [0, 1], got 2.0"
    )
    assert not out.exists()


def test_a_config_subclass_keeps_its_parents_checks() -> None:
    from dataclasses import dataclass

    from gvdn.agents.dqn import DQNConfig
    from gvdn.errors import check_ranges

    @dataclass(frozen=True)
    class Warm(DQNConfig):
        warm_start: int = 0

        def __post_init__(self) -> None:
            super().__post_init__()
            check_ranges(self, warm_start=">= 0")

    assert Warm(warm_start=3).warm_start == 3
    with pytest.raises(ConfigError, match=r"hidden must be in \[1, 4096\]"):
        Warm(hidden=0)
    with pytest.raises(ConfigError, match="warm_start must be >= 0"):
        Warm(warm_start=-1)


def test_every_shipped_config_loads_and_every_dialog_study_result_has_its_config() -> None:
    """A config under configs/ that no longer loads (a renamed option) would fail only when a
    researcher runs it; the dialog study's published JSON must name a row whose config is there."""
    repo = Path(__file__).resolve().parents[2]
    configs = sorted((repo / "configs").rglob("*.toml"))
    assert len(configs) >= 10
    for path in configs:
        if "[cross-house]" in path.read_text(encoding="utf-8"):
            load_spec(path)  # an experiment's grid spec (gvdn reproduce --experiment)
            load_spec(path, quick=True)
        else:
            load_config(path)
    study = {p.stem for p in (repo / "configs" / "dialog-study").glob("*.toml")}
    for result in (repo / "docs" / "results" / "dialog-study").glob("*.json"):
        row = result.name.split("__")[0]
        assert row in study | {"O_tcbot_dialog", "SB3", "SB3warm"}, result.name
