"""Training across houses (docs/design.md §9): a house per episode, one dialog vocabulary (the union),
evaluation on a house the run never saw."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gvdn.cli import main
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.errors import ConfigError
from gvdn.experiments.config import build_config
from gvdn.experiments.policies import load_policy
from gvdn.experiments.runner import VOCABULARY_FILE, train
from gvdn.experiments.training import GroupTrainer
from gvdn.world.house_sets import expand_houses

from ..conftest import DATA_DIR, requires_all_scans

A, B, UNSEEN = "procedural-1-1x2x2", "procedural-3-1x2x2", "procedural-2-1x2x2"
"""small procedural houses (the default scene features have one size in every house)"""


@pytest.mark.parametrize("method", ["gvdn-d", "nav-rbd-a2c", "nav-dqn"])
def test_a_run_across_two_houses_visits_both(method: str) -> None:
    config = build_config(method=method, house=f"{A},{B}", frames=2000, eval_every=1000,
                          eval_episodes=20)  # fmt: skip
    trainer = GroupTrainer([config])
    assert [h.name for h in trainer.houses] == [A, B]
    own = [set(dialog_vocabulary(h)) for h in trainer.houses]
    assert trainer.vocabulary == tuple(sorted(own[0] | own[1]))
    seen = np.zeros(2, dtype=np.int64)
    for _ in range(150):
        trainer.train_step()
        seen += np.bincount(trainer.envs.house_index, minlength=2)
    assert (seen > 0).all()
    targets, poses = trainer.eval_episodes
    houses = trainer.world.house_of_pose(poses)
    assert set(houses.tolist()) == {0, 1}
    for t, p, h in zip(targets, poses, houses, strict=True):  # each episode's target is its house's
        assert trainer.envs.rules.target_house[t] == h
        assert p - trainer.world.pose_offset[h] in set(trainer.targets[t].start_poses.tolist())
    row = trainer.record_evaluation()[0]
    result = trainer.evaluate()  # the same episodes again: the same outcomes, house by house
    assert row["success_rate"] == round(result.success_rate, 6)
    rates = result.per_house([A, B])
    counts = np.bincount(houses, minlength=2)
    assert result.success.sum() == pytest.approx(sum(rates[h] * counts[i] for i, h in enumerate([A, B])))


def test_evaluation_on_a_house_never_seen(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = build_config(method="gvdn-d", house=A, frames=1000, eval_every=1000, eval_episodes=10)
    run = train(config, tmp_path / "run", tensorboard=False)
    record = json.loads((run / VOCABULARY_FILE).read_text())
    assert record["houses"] == [A] and record["vocabulary"] == list(load_policy(run).vocabulary)
    result = load_policy(run).evaluate_on([UNSEEN], 30)
    assert len(result.success) == 30
    assert main(["evaluate", str(run), "--house", UNSEEN, "--episodes", "12", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["summary"]
    assert out["house"] == UNSEEN and out["trained_on"] == A and out["episodes"] == 12


def test_houses_whose_features_differ_in_size_are_refused() -> None:
    with pytest.raises(ConfigError, match="fixed dimension"):
        semantic = {"visual": "semantic"}  # its size depends on each house's vocabulary
        GroupTrainer([build_config(method="nav-dqn", house=f"{A},procedural-2-1x2x2", task=semantic)])
    assert expand_houses(f" {A} , {B}") == [A, B]
    with pytest.raises(ConfigError):
        expand_houses(f"{A},{A}")


REAL_A, REAL_B, REAL_UNSEEN = "17DRP5sb8fy", "HxpKQynjfin", "zsNo4HB9uLZ"
"""three small Matterport scans that are neither of the paper's houses (train, train, val)"""


@requires_all_scans
@pytest.mark.parametrize("method", ["nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a"])
def test_every_method_trains_on_a_scan_other_than_the_papers(method: str, tmp_path: Path) -> None:
    config = build_config(method=method, house=REAL_A, frames=1000, eval_every=500, eval_episodes=10,
                          data_dir=str(DATA_DIR))  # fmt: skip
    run = train(config, tmp_path / "run", tensorboard=False)
    rows = (run / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 3  # header, frames 0, 500, 1000
    policy = load_policy(run)
    assert policy.obs_dim == GroupTrainer([build_config(
        method=method, house="house-I", data_dir=str(DATA_DIR))]).envs.obs_dim  # fmt: skip


@requires_all_scans
def test_training_across_real_scans_and_evaluating_on_an_unseen_one(tmp_path: Path) -> None:
    config = build_config(method="gvdn-a", house=f"{REAL_A},{REAL_B}", frames=1000, eval_every=1000,
                          eval_episodes=10, data_dir=str(DATA_DIR))  # fmt: skip
    run = train(config, tmp_path / "run", tensorboard=False)
    record = json.loads((run / VOCABULARY_FILE).read_text())
    assert record["houses"] == [REAL_A, REAL_B]
    result = load_policy(run).evaluate_on([REAL_UNSEEN], 20)
    assert len(result.success) == 20 and set(result.per_house([REAL_UNSEEN])) == {REAL_UNSEEN}
