"""TC-Bot's training of the dialog agent in the paper's loop: the warm start stores the RBD
script's dialogs without spending navigation frames, the replay refresh empties and refills
the buffer, and the options (with the NLU error model) are saved and resume exactly."""

from __future__ import annotations

import csv
import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gvdn.cli import main
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import run_dialog
from gvdn.experiments.config import build_config, read_config
from gvdn.experiments.dialog_record import DIALOGS_FILE
from gvdn.experiments.streams import dialog_streams
from gvdn.experiments.evaluation import evaluation_set
from gvdn.experiments.runner import CONFIG_FILE, METRICS_FILE, train_group
from gvdn.experiments.training import GroupTrainer

from ..conftest import DATA_DIR, requires_data

TCBOT = {"warm_start_dialogs": 60, "refresh_every_dialogs": 40, "refresh_dialogs": 20,
         "refresh_threshold": 0.0}  # fmt: skip


def _config(seed: int = 0, frames: int = 3000, **dialog: object) -> object:
    return build_config(method="gvdn-d", house="house-I", seed=seed, frames=frames, eval_every=1000,
                        eval_episodes=20, data_dir=str(DATA_DIR), dialog_dqn=dialog or None)  # fmt: skip


def _rows(run: Path) -> list[dict[str, str]]:
    with (run / METRICS_FILE).open() as f:
        return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in csv.DictReader(f)]


@requires_data
def test_a_warm_start_stores_script_dialogs_and_spends_no_frame() -> None:
    trainer = GroupTrainer([_config(warm_start_dialogs=60)])
    assert trainer.schedule is not None
    trainer.schedule.warm_start()
    dqn = trainer.dialog_agent
    info = trainer.schedule.seeds[0].warm_start
    assert trainer.frames == 0 and info["navigation_frames"] == 0
    assert info["dialogs"] == 60 and int(dqn.buffer.size[0]) == info["turns"]
    assert int(dqn.collected[0]) == 0  # not counted as turns collected: no update is paced by them
    # replay the warm start's draws: every stored act is the RBD script's, dialog after dialog
    world = trainer.world
    targets, poses = evaluation_set(world, np.random.default_rng(dialog_streams(0)[1]), 60)
    actions, rewards, states, successes = [], [], [], 0
    for t, p in zip(targets.tolist(), poses.tolist(), strict=True):
        record: list = []
        result = run_dialog(trainer.house, trainer.targets[t], p, RuleDialogPolicy(), record=record,
                            perception=trainer.config.task.perception)  # fmt: skip
        actions += [turn.action for turn in record]
        rewards += [turn.reward for turn in record]
        states += [turn.state for turn in record]
        successes += result.success
    n = info["turns"]
    assert dqn.buffer.action[0, :n].tolist() == actions
    assert dqn.buffer.reward[0, :n].tolist() == pytest.approx(rewards)
    assert np.array_equal(dqn.buffer.obs[0, :n].numpy(), np.stack(states))
    assert info["successes"] == successes


@requires_data
def test_a_warm_start_stops_before_the_dialog_that_would_overflow_the_buffer() -> None:
    base = _config(warm_start_dialogs=5000)
    small = dataclasses.replace(base.dialog_dqn, buffer_size=300)  # type: ignore[attr-defined]
    trainer = GroupTrainer([dataclasses.replace(base, dialog_dqn=small)])  # type: ignore[type-var]
    trainer.schedule.warm_start()  # type: ignore[union-attr]
    info = trainer.schedule.seeds[0].warm_start  # type: ignore[union-attr]
    assert 0 < info["dialogs"] < 5000
    assert 300 - 20 < info["turns"] <= 300 == trainer.dialog_agent.buffer.capacity


@requires_data
def test_the_refresh_empties_the_buffer_and_refills_it_with_the_policys_dialogs() -> None:
    trainer = GroupTrainer([_config(warm_start_dialogs=60, refresh_every_dialogs=10,
                                    refresh_dialogs=25, refresh_threshold=0.0)])  # fmt: skip
    schedule, dqn = trainer.schedule, trainer.dialog_agent
    schedule.warm_start()
    warm = int(dqn.buffer.size[0])
    schedule.dialogs_ended(np.array([9]), np.array([9]), 0.0)  # not yet due
    assert int(dqn.buffer.size[0]) == warm and not schedule.seeds[0].refreshes
    schedule.dialogs_ended(np.array([1]), np.array([10]), 0.0)  # due: threshold 0 → a refresh
    [event] = schedule.seeds[0].refreshes
    assert event["refreshed"] and event["dialogs"] == 10
    refill = int(dqn.buffer.size[0])
    assert 25 <= refill <= 25 * 20 and refill != warm
    # a threshold above every rate never refreshes: the buffer keeps what it had
    strict = GroupTrainer([_config(warm_start_dialogs=60, refresh_every_dialogs=10,
                                   refresh_threshold=1.0)])  # fmt: skip
    strict.schedule.warm_start()
    before = strict.dialog_agent.buffer.action[0].clone()
    strict.schedule.dialogs_ended(np.array([10]), np.array([10]), 0.0)
    assert not strict.schedule.seeds[0].refreshes[0]["refreshed"]
    assert bool((strict.dialog_agent.buffer.action[0] == before).all())


@requires_data
def test_tcbot_options_are_saved_and_resume_exactly(tmp_path: Path) -> None:
    config = _config(**TCBOT)
    config = dataclasses.replace(config, operator=dataclasses.replace(  # type: ignore[type-var]
        config.operator, slot_error=0.1, intent_error=0.05))  # type: ignore[attr-defined]
    whole = train_group([config], [tmp_path / "whole"], tensorboard=False)[0]
    part = tmp_path / "part"
    train_group([config], [part], stop_after_evals=2, tensorboard=False)
    assert len(_rows(part)) < len(_rows(whole))
    train_group([config], [part], tensorboard=False)
    assert _rows(part) == _rows(whole)
    saved = tomllib.loads((whole / CONFIG_FILE).read_text())
    assert saved["dialog_dqn"]["warm_start_dialogs"] == 60
    assert saved["dialog_dqn"]["refresh_every_dialogs"] == 40
    assert saved["operator"]["slot_error"] == 0.1 and saved["operator"]["intent_error"] == 0.05
    assert read_config(whole / CONFIG_FILE) == config
    record = json.loads((whole / DIALOGS_FILE).read_text())
    schedule = record["dialog_schedule"]
    assert schedule["warm_start"]["dialogs"] == 60 and schedule["refreshes"]
    assert json.loads((part / DIALOGS_FILE).read_text()) == record
    assert all("ceiling" in v for h in record["houses"] for v in h["viewpoints"])


@requires_data
def test_the_options_are_set_from_the_cli_and_a_seed_trains_alike_alone_and_in_a_group(tmp_path: Path) -> None:
    args = ["train", "--method", "gvdn-d", "--frames", "2000", "--eval-every", "1000",
            "--eval-episodes", "20", "--data-dir", str(DATA_DIR), "--no-progress",
            "--set", "dialog_dqn.warm_start_dialogs=60", "--set", "dialog_dqn.refresh_every_dialogs=40",
            "--set", "operator.slot_error=0.1", "--set", "operator.intent_error=0.05"]  # fmt: skip
    assert main([*args, "--seed", "1", "--out", str(tmp_path / "alone")]) == 0
    assert main([*args, "--seeds", "0-1", "--out", str(tmp_path / "group")]) == 0
    alone = tmp_path / "alone"
    saved = read_config(alone / CONFIG_FILE)
    assert saved.dialog_dqn.warm_start_dialogs == 60 and saved.operator.intent_error == 0.05
    grouped = tmp_path / "group" / "gvdn-d__house-I__1"
    first = lambda run: {k: v for k, v in _rows(run)[1].items() if not k.startswith(("td_", "mean_q", "dialog_td", "dialog_mean_q"))}  # noqa: E731
    assert first(alone) == first(grouped)
    a = json.loads((alone / DIALOGS_FILE).read_text())["dialog_schedule"]
    g = json.loads((grouped / DIALOGS_FILE).read_text())["dialog_schedule"]
    assert a["warm_start"] == g["warm_start"]
