"""Issue 30, row 5: a checkpoint or policy is refused by a run whose config.toml is another
run's (method, houses, seed, features, perception), naming every field that differs."""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import pytest
import tomli_w

from gvdn.cli import main
from gvdn.errors import CheckpointError
from gvdn.experiments.config import build_config, read_config
from gvdn.experiments.policies import load_policy
from gvdn.experiments.runner import train

from ..conftest import DATA_DIR, requires_data

pytestmark = requires_data


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = build_config(method="nav-dqn", house="house-I", frames=100, eval_every=100,
                          eval_episodes=2, data_dir=str(DATA_DIR))  # fmt: skip
    return train(config, tmp_path_factory.mktemp("runs") / "nav-dqn", tensorboard=False)


def _tampered(run: Path, tmp_path: Path, keep: tuple[str, ...], **changes: object) -> Path:
    """A copy of ``run`` keeping ``keep`` files, whose config.toml says ``changes``."""
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("config.toml", "metrics.csv", "vocabulary.json", *keep):
        shutil.copy(run / name, copy / name)
    data = tomllib.loads((copy / "config.toml").read_text())
    for key, value in changes.items():
        *tables, field = key.split(".")
        where = data
        for t in tables:
            where = where[t]
        where[field] = value
    (copy / "config.toml").write_text(tomli_w.dumps(data))
    return copy


def test_evaluate_refuses_another_runs_checkpoint_naming_each_field(run, tmp_path,
                                                                    capsys) -> None:  # fmt: skip
    copy = _tampered(run, tmp_path, ("checkpoint.pt",), seed=7,
                     **{"task.perception.mode": "annotated"})  # fmt: skip
    assert main(["evaluate", str(copy), "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "checkpoint.pt: it is not this run's" in err and "\n" not in err
    assert "seed 0 (config.toml: 7)" in err and "task.perception" in err
    assert "method" not in err  # only the fields that differ


def test_resume_refuses_another_runs_checkpoint(run, tmp_path) -> None:
    copy = _tampered(run, tmp_path, ("checkpoint.pt",), seed=3, frames=200)
    with pytest.raises(CheckpointError, match=r"seed 0 \(config.toml: 3\)"):
        train(read_config(copy / "config.toml"), copy, tensorboard=False)


def test_a_published_policy_is_checked_too(run, tmp_path) -> None:
    copy = _tampered(run, tmp_path, ("policy.pt",), house="house-II")
    with pytest.raises(CheckpointError, match=r"policy\.pt: .*house 'house-I' \(config.toml: 'house-II'\)"):
        load_policy(copy)


def test_the_runs_own_checkpoint_and_policy_load(run, tmp_path) -> None:
    assert load_policy(run).frames == 100
    copy = _tampered(run, tmp_path, ("policy.pt",))
    assert load_policy(copy).frames == 100


def test_resume_refuses_a_checkpoint_of_another_config_naming_each_field(run, tmp_path,
                                                                         capsys) -> None:  # fmt: skip
    """Issue 46, row 3: not only the identity fields: any field that changes training."""
    copy = _tampered(run, tmp_path, ("checkpoint.pt",), **{"dqn.lr": 0.01, "task.noise": 0.5})
    config = read_config(copy / "config.toml")
    assert main(["train", "--method", "nav-dqn", "--house", "house-I", "--frames", "100",
                 "--eval-every", "100", "--eval-episodes", "2", "--data-dir", str(DATA_DIR),
                 "--set", "dqn.lr=0.01", "--set", "task.noise=0.5", "--out", str(copy),
                 "--no-progress"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert "checkpoint.pt: it is not this run's" in err and "\n" not in err
    assert f"dqn.lr {run_lr(run)} (config.toml: 0.01)" in err and "task.noise" in err
    assert "seed" not in err and "data_dir" not in err  # only the fields that differ
    assert not (copy / "done").exists() and config == read_config(copy / "config.toml")


def run_lr(run: Path) -> float:
    return read_config(run / "config.toml").dqn.lr
