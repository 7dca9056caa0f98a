"""Seed groups (docs/design.md §11): a seed trains the same in a group as alone, groups are
deterministic, resume after SIGKILL with identical metrics, and every config field acts."""

from __future__ import annotations

import csv
import dataclasses
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from gvdn.experiments.config import build_config
from gvdn.experiments.runner import (
    CHECKPOINT_FILE,
    DONE_FILE,
    METRICS_FILE,
    PENDING_FILE,
    recover_pending,
    train_group,
)
from gvdn.experiments.training import GroupTrainer

from ..conftest import DATA_DIR, requires_data


def _rows(run: Path) -> list[dict[str, str]]:
    with (run / METRICS_FILE).open() as f:
        return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in csv.DictReader(f)]


def _config(method: str, seed: int, **kw: object) -> object:
    values = dict(method=method, house="house-I", seed=seed, frames=3000, eval_every=1000,
                  eval_episodes=30, data_dir=str(DATA_DIR))  # fmt: skip
    values.update(kw)
    return build_config(**values)


def _trained(method: str, seeds: list[int], frames: int) -> GroupTrainer:
    trainer = GroupTrainer([_config(method, s, frames=frames) for s in seeds])
    trainer.record_evaluation()
    while trainer.frames < frames:
        trainer.train_step()
        if trainer.frames % 1000 == 0:
            trainer.record_evaluation()
    return trainer


def _weights(trainer: GroupTrainer, i: int) -> list[torch.Tensor]:
    agents = [a for a in (trainer.central, trainer.dialog_agent) if a is not None]
    out = []
    for agent in agents:
        state = agent.state_dict()[i]  # type: ignore[attr-defined]
        out += [state[k] for k in ("q", "actor", "critic") if k in state]
    return out


@requires_data
@pytest.mark.parametrize("method", ["nav-dqn", "gvdn-a", "nav-rbd-a2c", "gvdn-d", "gvdn-a+memory"])
def test_a_seed_trained_in_a_group_equals_the_seed_trained_alone(method: str) -> None:
    """To the bit: every network weight and every metric. Fails without MKL's strict
    reproducibility or with a batch of one multiplied by torch's own kernel
    (`gvdn.agents.stacked.baddbmm`): A2C's weights then differ from the first update; and with
    the DQNs' loss logs summed over a chunk of steps, whose length follows the group's size."""
    alone = _trained(method, [1], 2000)
    group = _trained(method, [0, 1, 2], 2000)
    assert alone.central.updates[0] > 0 and group.central.updates[1] == alone.central.updates[0]
    for a, g in zip(_weights(alone, 0), _weights(group, 1), strict=True):
        assert torch.equal(a, g)
    assert len(alone.rows[0]) == len(group.rows[1]) == 3
    for a, g in zip(alone.rows[0], group.rows[1], strict=True):
        for k in a:
            if k != "wall_seconds":
                assert g[k] == a[k], k
    assert group.rows[0] != group.rows[1]  # the other seeds are other runs


@requires_data
def test_groups_are_deterministic(tmp_path: Path) -> None:
    configs = [_config("gvdn-d", s, frames=2000) for s in (0, 1)]
    a = train_group(configs, [tmp_path / "a" / str(s) for s in (0, 1)], tensorboard=False)
    b = train_group(configs, [tmp_path / "b" / str(s) for s in (0, 1)], tensorboard=False)
    assert [_rows(r) for r in a] == [_rows(r) for r in b]


@requires_data
def test_a_group_killed_mid_run_resumes_with_identical_metrics(tmp_path: Path) -> None:
    args = ["--method", "nav-rbd-dqn", "--frames", "6000", "--eval-every", "1000",
            "--eval-episodes", "20", "--seeds", "0-2", "--data-dir", str(DATA_DIR), "--no-progress"]  # fmt: skip
    whole = tmp_path / "whole"
    subprocess.run([sys.executable, "-m", "gvdn", "train", *args, "--out", str(whole)], check=True)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "gvdn", "train", *args, "--out", str(killed)])
    runs = [killed / f"nav-rbd-dqn__house-I__{s}" for s in range(3)]
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if all((r / METRICS_FILE).exists() and len(_rows(r)) >= 3 for r in runs):
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL  # it was killed, it did not finish
    assert not any((r / DONE_FILE).exists() for r in runs)
    assert all(len(_rows(r)) < 7 for r in runs)  # mid-run: 7 rows make a whole run
    subprocess.run([sys.executable, "-m", "gvdn", "train", *args, "--out", str(killed)], check=True)
    for r in runs:
        assert _rows(r) == _rows(whole / r.name)
        assert (r / DONE_FILE).exists()


def test_an_interrupted_commit_is_finished_or_undone(tmp_path: Path) -> None:
    from gvdn.experiments.storage import load_torch, save_torch

    dirs = [tmp_path / str(i) for i in range(3)]
    for d in dirs:
        d.mkdir()
        save_torch(d / CHECKPOINT_FILE, {"frames": 1000})
    # killed in the write phase: seed 2's pending file was never written → undo
    for d in dirs[:2]:
        save_torch(d / PENDING_FILE, {"frames": 2000})
    recover_pending(dirs)
    assert not any((d / PENDING_FILE).exists() for d in dirs)
    assert {load_torch(d / CHECKPOINT_FILE)["frames"] for d in dirs} == {1000}
    # killed in the rename phase: seed 0 renamed already → finish
    save_torch(dirs[0] / CHECKPOINT_FILE, {"frames": 2000})
    for d in dirs[1:]:
        save_torch(d / PENDING_FILE, {"frames": 2000})
    recover_pending(dirs)
    assert {load_torch(d / CHECKPOINT_FILE)["frames"] for d in dirs} == {2000}


@requires_data
def test_the_dialog_dqn_has_its_own_update_period_and_exploration() -> None:
    """Both were ignored before: GVDN-D updated its dialog DQN on the central agent's period,
    and the dialog agent explored by a separate schedule whatever dialog_dqn.eps_* said."""
    base = _config("gvdn-d", 0, frames=6000)
    slow = dataclasses.replace(base.dialog_dqn, update_every_episodes=45, learning_starts=0)
    trainer = GroupTrainer([dataclasses.replace(base, dialog_dqn=slow)])
    while trainer.frames < 5000:
        trainer.train_step()
    episodes = int(trainer.central.episodes[0])
    assert episodes >= 90
    assert trainer.central.updates[0] == episodes // 20  # the central DQN's period: 20
    assert trainer.dialog_agent.updates[0] == episodes // 45  # the dialog DQN's own: 45
    greedy = dataclasses.replace(base.dialog_dqn, eps_start=0.0, eps_end=0.0)
    trainer = GroupTrainer([dataclasses.replace(base, dialog_dqn=greedy)])
    states = np.random.default_rng(0).random((64, trainer.dialog_agent.q.shape[0])).astype(np.float32)
    seeds = np.zeros(64, dtype=np.int64)
    explored = trainer.dialog_agent.act(states, seeds, True, 0.0)
    assert np.array_equal(explored, trainer.dialog_agent.act(states, seeds, False, 0.0))
