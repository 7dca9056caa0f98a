"""gvdn demo: a narrated greedy episode on a procedural house and its map picture."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gvdn.cli import main
from gvdn.dialog.state import visible_categories
from gvdn.errors import ConfigError
from gvdn.experiments.demo import narrate, run_episode, save_demo, train_demo_run
from gvdn.experiments.policies import load_policy
from gvdn.world.house import N_VIEWS

SEED = 0
HOUSE = "procedural-1-1x2x2"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rbd_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny Nav-RBD-DQN run: its rule trigger asks on the first step, so a dialog happens."""
    return train_demo_run(HOUSE, tmp_path_factory.mktemp("demo"), method="nav-rbd-dqn", frames=1000)


def test_episode_is_consistent_and_narrated(rbd_run: Path, tmp_path: Path) -> None:
    trainer = load_policy(rbd_run)
    episode = run_episode(trainer, seed=SEED)
    steps = episode.steps
    assert 1 <= len(steps) <= trainer.config.task.max_steps
    assert steps[0].pose_before == episode.start_pose
    for a, b in zip(steps, steps[1:], strict=False):
        assert b.pose_before == a.pose_after
    assert steps[0].action == "dialog" and steps[0].source == "rule trigger"
    for s in episode.dialogs:
        assert s.pose_after == s.pose_before and s.dialog is not None
    # every dialog with commands is followed by them, in order, until they run out or the
    # episode ends; a dialog without commands by the policy's (or the trigger's) next step
    with_commands = 0
    for i, s in enumerate(steps):
        if s.dialog is None:
            continue
        following = steps[i + 1 : i + 1 + len(s.dialog.commands)]
        assert [f.action for f in following] == list(s.dialog.commands)[: len(following)]
        assert all(f.source == "operator command" for f in following)
        assert i + 1 == len(steps) or s.dialog.commands or steps[i + 1].source != "operator command"
        with_commands += bool(s.dialog.commands)
    assert with_commands >= 1  # the seed's episode has a dialog that gave commands
    reached = int(steps[-1].pose_after) in set(episode.target.poses.tolist())
    assert episode.success == reached
    text = narrate(episode)
    assert " 1. talk to the operator [rule trigger]" in text
    assert "Robot: " in text and "Operator: " in text
    # each dialog is narrated with what the run's perception shows the robot
    seen = visible_categories(episode.house, steps[0].pose_before // N_VIEWS, "line-of-sight")
    assert f"(the robot sees, line-of-sight, largest first: {', '.join(seen) or 'nothing'})" in text
    assert ("Success:" if episode.success else "Failure:") in text
    png, txt = save_demo(episode, tmp_path, SEED)
    assert png.read_bytes()[:8] == PNG_MAGIC and txt.read_text() == text + "\n"
    assert all(0 <= s.pose_after // N_VIEWS < episode.house.n_viewpoints for s in steps)


def test_unknown_target_lists_the_houses_targets(rbd_run: Path) -> None:
    trainer = load_policy(rbd_run)
    with pytest.raises(ConfigError, match="this house's targets are"):
        run_episode(trainer, target="no such thing")
    name = trainer.targets[0].category
    assert run_episode(trainer, target=name.upper()).target.category == name


def test_gvdn_demo_trains_a_small_run_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        ["demo", "--house", HOUSE, "--frames", "1000", "--out", str(tmp_path), "--seed", "1"]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "no --run given: training gvdn-d" in out and "\n 1. " in out
    [png] = list(tmp_path.glob("demo_*.png"))
    assert (
        png.read_bytes()[:8] == PNG_MAGIC and (tmp_path / f"gvdn-d__{HOUSE}__0" / "done").exists()
    )
    assert main(["demo", "--run", str(tmp_path / "missing"), "--out", str(tmp_path)]) == 2


def test_without_a_seed_the_demo_picks_and_explains_an_illustrative_episode(rbd_run: Path) -> None:
    from gvdn.experiments.demo import pick_episode

    trainer = load_policy(rbd_run)
    episode, seed, why = pick_episode(trainer)
    assert why.startswith(f"seed {seed}: ")
    # it explains what it picked: a successful episode with a dialog when there is one
    assert ("whose episode succeeds with a dialog" in why) == bool(episode.success and episode.dialogs)
    assert narrate(episode) == narrate(run_episode(trainer, seed=seed))  # replayable with --seed


def test_demo_run_under_annotated_perception_narrates_it(tmp_path: Path) -> None:
    run = train_demo_run(HOUSE, tmp_path, method="nav-rbd-dqn", frames=500, perception="annotated")
    assert run.name.endswith("__annotated")
    trainer = load_policy(run)
    assert trainer.config.task.perception.mode == "annotated"
    episode = run_episode(trainer, seed=SEED)
    seen = visible_categories(episode.house, episode.start_pose // N_VIEWS, "annotated")
    assert f"(the robot sees, annotated, largest first: {', '.join(seen) or 'nothing'})" in narrate(
        episode
    )


def test_labels_of_neighbouring_dialog_viewpoints_take_different_slots() -> None:
    """The map's dialog labels overlapped at neighbouring viewpoints."""
    from gvdn.experiments.demo import _label_slot

    extent = np.array([16.0, 8.0])
    placed = [(np.array([0.0, 0.0]), _label_slot(np.array([0.0, 0.0]), [], extent))]
    near = _label_slot(np.array([3.3, 0.1]), placed, extent)
    far = _label_slot(np.array([12.0, 5.0]), placed, extent)
    assert placed[0][1] == 0 and near != 0 and far == 0
