"""The dialog memory of the +memory methods: what the central agent sees of its dialogs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gvdn.agents.memory import MEMORY_DIM, DialogMemory
from gvdn.errors import ConfigError
from gvdn.experiments.methods import method_order, method_spec


def test_a_failed_dialog_changes_the_state_where_it_failed() -> None:
    memory = DialogMemory(2, 5, max_steps=50)
    here = np.array([1, 3])
    before = memory.features(here)
    assert before.shape == (2, MEMORY_DIM) and (before[:, :3] == 0).all() and (before[:, 3] == 1).all()
    memory.record(here, here, asked=np.array([True, True]), helped=np.array([False, True]))
    after = memory.features(here)
    assert after[0].tolist() == pytest.approx([1, 1, 0, 0, 0.1])  # asked, failed, not been away, just talked, 1 dialog
    assert after[1].tolist() == pytest.approx([1, 0, 0, 0, 0.1])  # asked, succeeded
    memory.record(here, np.array([2, 3]), asked=np.array([False, False]), helped=np.array([False, False]))
    assert memory.features(np.array([1, 3]))[0, 2] == 1  # robot 0 left viewpoint 1: back there it has been
    assert memory.features(np.array([2, 3]))[:, 3].tolist() == pytest.approx([1 / 50, 1 / 50])
    memory.reset(np.array([True, False]))
    assert memory.features(here)[0].tolist() == before[0].tolist()
    assert memory.features(here)[1, 0] == 1


def test_extension_names_are_their_base_method_plus_the_extension() -> None:
    spec = method_spec("gvdn-a+memory")
    assert spec.memory and spec.central == "a2c" and spec.dialog == "learned" and spec.label == "GVDN-A+memory"
    assert not method_spec("gvdn-a").memory
    with pytest.raises(ConfigError, match="gvdn-a\\+memory"):
        method_spec("gvdn-a+recall")
    assert method_order(["gvdn-a+memory", "nav-dqn", "gvdn-a"]) == ["nav-dqn", "gvdn-a", "gvdn-a+memory"]


def test_a_memory_run_resumes_with_its_memory_to_the_same_numbers(tmp_path: Path) -> None:
    """The central agent sees 5 more inputs; the memory is checkpointed with the robots, so a
    run stopped after one evaluation and resumed ends as the uninterrupted run does."""
    from gvdn.experiments.config import build_config
    from gvdn.experiments.runner import METRICS_FILE, train

    config = build_config(method="gvdn-d+memory", house="procedural-4", frames=1200, eval_every=400,
                          eval_episodes=5)  # fmt: skip
    whole = train(config, tmp_path / "whole", tensorboard=False)
    train(config, tmp_path / "part", stop_after_evals=1, tensorboard=False)
    part = train(config, tmp_path / "part", tensorboard=False)

    def rows(run: Path) -> list[str]:  # without the wall-clock column
        return [line.rsplit(",", 1)[0] for line in (run / METRICS_FILE).read_text().splitlines()]

    assert rows(whole) == rows(part)
