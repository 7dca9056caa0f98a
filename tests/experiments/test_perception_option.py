"""The ``perception`` option through configs, run directories, the trainer and the CLI:
recorded in each run's config.toml and the same for features and dialogs in one run."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from gvdn.agents.hierarchy import DIALOG
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.cli import main
from gvdn.dialog.state import visible_categories
from gvdn.errors import ConfigError
from gvdn.experiments.config import (
    ExperimentConfig,
    build_config,
    dumps_toml,
    load_config,
    perception_override,
    saved_config,
)
from gvdn.experiments.grid import paper_grid
from gvdn.experiments.policies import load_policy
from gvdn.experiments.runner import CONFIG_FILE, train
from gvdn.experiments.training import GroupTrainer
from gvdn.world.features import feature_table
from gvdn.world.house import N_VIEWS
from gvdn.world.perception import PERCEPTIONS, Perception

HOUSE = "procedural-0"


def test_defaults_are_line_of_sight_and_scene() -> None:
    task = ExperimentConfig().task
    assert task.perception == PERCEPTIONS["line-of-sight"] and task.visual == "scene"
    text = dumps_toml(ExperimentConfig())
    assert '[task.perception]\nmode = "line-of-sight"\nrange_m = 8.0\nmin_box_px = 8' in text


def test_perception_round_trips_through_toml(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('method = "gvdn-d"\n[task.perception]\nmode = "line-of-sight"\nrange_m = 6\n')
    config = load_config(path)
    assert config.task.perception == Perception(range_m=6.0)
    path.write_text(dumps_toml(config))
    assert load_config(path) == config
    # --perception overrides the mode only: the file's range stays
    assert load_config(path, task=perception_override("annotated")).task.perception == Perception(
        "annotated", range_m=6.0
    )


def test_bad_perception_in_a_config_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('[task.perception]\nmode = "x-ray"\n')
    with pytest.raises(ConfigError, match="unknown perception 'x-ray'"):
        load_config(path)
    with pytest.raises(ConfigError, match="unknown perception"):
        perception_override("x-ray")
    with pytest.raises(ConfigError, match="range_m"):
        build_config(task={"perception": {"range_m": -1}})


def test_runs_saved_before_perception_existed_read_as_annotated() -> None:
    old = tomllib.loads(dumps_toml(ExperimentConfig()))
    del old["task"]["perception"]
    assert saved_config(old).task.perception.mode == "annotated"
    assert saved_config(tomllib.loads(dumps_toml(ExperimentConfig()))) == ExperimentConfig()


def test_grid_passes_the_perception_to_every_run() -> None:
    spec = paper_grid(
        methods=("nav-dqn", "gvdn-d"), houses=(HOUSE,), seeds=(0,), perception="annotated"
    )
    assert {c.task.perception.mode for c in spec.configs()} == {"annotated"}
    assert {c.task.perception.mode for c in paper_grid(houses=(HOUSE,), seeds=(0,)).configs()} == {
        "line-of-sight"
    }


@pytest.mark.parametrize("mode", ["annotated", "line-of-sight"])
def test_trainer_features_and_dialogs_see_the_same(mode: str) -> None:
    config = build_config(method="gvdn-d", house=HOUSE, frames=1000, eval_every=500,
                          task=perception_override(mode))  # fmt: skip
    trainer = GroupTrainer([config])
    assert trainer.envs.perception.mode == mode
    assert trainer.visual is feature_table(trainer.house, config.task.visual, mode)
    n = trainer.envs.n_envs
    trainer.coordinator.talk(np.full(n, DIALOG), False, 0.0, learn=False)
    batch = trainer.coordinator.dialogs
    lay, vocab = batch.layout, batch.vocabulary
    for r in range(n):  # Objs of each dialog's state: what the perception sees there
        objs = batch.vectors[r, lay.objs : lay.objs + lay.n_categories]
        seen = {vocab[i] for i in np.flatnonzero(objs)}
        v = int(trainer.envs.poses[r]) // N_VIEWS
        assert seen == set(visible_categories(trainer.house, v, mode)) & set(vocab)
    rule = RuleDialogAgent(trainer.house, 1, perception=mode)  # the script informs the same
    names = batch.names
    for v in range(trainer.house.n_viewpoints):
        informs = [names[a][7:-1] for a in rule.table[v, : rule.lengths[v]] if names[a].startswith("inform(")]
        assert informs == visible_categories(trainer.house, v, mode)
    # the two modes do see differently in this house
    other = "line-of-sight" if mode == "annotated" else "annotated"
    assert any(
        visible_categories(trainer.house, v, mode) != visible_categories(trainer.house, v, other)
        for v in range(trainer.house.n_viewpoints)
    )


def test_run_directory_records_the_perception(tmp_path: Path) -> None:
    config = build_config(method="nav-rbd-dqn", house=HOUSE, frames=500, eval_every=500,
                          eval_episodes=10, task=perception_override("annotated"))  # fmt: skip
    run = train(config, tmp_path / "run", tensorboard=False)
    saved = tomllib.loads((run / CONFIG_FILE).read_text())
    assert saved["task"]["perception"]["mode"] == "annotated"
    assert load_policy(run).config.task.perception.mode == "annotated"
    # the same directory with another perception is another experiment
    with pytest.raises(ConfigError, match="different config"):
        train(build_config(method="nav-rbd-dqn", house=HOUSE, frames=500, eval_every=500,
                           eval_episodes=10), tmp_path / "run")  # fmt: skip


@pytest.mark.parametrize(
    "argv",
    [
        ["perception", "--house", HOUSE, "--perception", "x-ray"],
        ["dialog", "--house", HOUSE, "--interactive", "--perception", "x-ray"],
        ["train", "--house", HOUSE, "--frames", "10", "--perception", "x-ray", "--out", "unused"],
        ["reproduce", "--houses", HOUSE, "--perception", "x-ray", "--out", "unused"],
        ["demo", "--house", HOUSE, "--perception", "x-ray", "--out", "unused"],
    ],
)
def test_unknown_perception_name_is_one_line_and_exit_2(
    argv: list[str],
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown perception 'x-ray'" in err
    assert not (tmp_path / "unused").exists()
