"""Checkpoints that are corrupted, doctored or unreadable: one line naming the file, exit 2.

A checkpoint carries the sha256 of its state (`gvdn.experiments.storage.save_torch`); loading
checks it, loads tensors, numbers and strings only, and refuses NaN or infinite values.
"""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import pytest
import torch

from gvdn.cli import main
from gvdn.errors import CheckpointError
from gvdn.experiments.config import build_config
from gvdn.experiments.policies import load_policy
from gvdn.experiments.runner import CHECKPOINT_FILE, DONE_FILE, train
from gvdn.experiments.storage import load_torch, save_torch

from ..conftest import DATA_DIR, requires_data

pytestmark = requires_data
FLAGS = ["--method", "nav-dqn", "--house", "house-I", "--frames", "2000", "--eval-every", "1000",
         "--eval-episodes", "10", "--data-dir", str(DATA_DIR), "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def half_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A nav-dqn run stopped at 1000 of its 2000 frames (a checkpoint, not done)."""
    config = build_config(method="nav-dqn", house="house-I", frames=2000, eval_every=1000,
                          eval_episodes=10, data_dir=str(DATA_DIR))  # fmt: skip
    out = tmp_path_factory.mktemp("runs") / "nav-dqn"
    train(config, out, stop_after_evals=1, tensorboard=False)
    assert not (out / DONE_FILE).exists()
    return out


@pytest.fixture
def run(half_run: Path, tmp_path: Path) -> Path:
    """A private copy of the half-trained run."""
    return Path(shutil.copytree(half_run, tmp_path / "run"))


def _weight(state: dict) -> torch.Tensor:
    """The central Q-network's parameters (one flat tensor)."""
    q = state["agents"][0]["q"]
    assert isinstance(q, torch.Tensor) and q.is_floating_point() and q.numel() >= 4000
    return q


def _overwrite_weight(path: Path, state: dict, n: int = 4000) -> None:
    """Overwrite ``n`` bytes of a weight tensor's data in the file with 0xFF (found by its
    bytes: torch stores tensors uncompressed)."""
    data = bytearray(path.read_bytes())
    at = data.find(_weight(state).numpy().tobytes()[:64])
    assert at >= 0
    data[at : at + n] = b"\xff" * n
    path.write_bytes(bytes(data))


def _one_line_error(capsys: pytest.CaptureFixture[str], command: str, path: Path) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"gvdn {command}: error: {path}"), err
    assert "\n" not in err and "Traceback" not in err and "weights_only" not in err
    return err


def test_a_checkpoint_carries_a_digest_and_loads_back(run: Path) -> None:
    raw = torch.load(run / CHECKPOINT_FILE, weights_only=True)
    assert raw["format"] == "gvdn-checkpoint" and len(raw["sha256"]) == 64
    assert load_torch(run / CHECKPOINT_FILE)["frames"] == 1000


def test_a_corrupted_weight_fails_the_digest_in_evaluate_and_train(run: Path, capsys) -> None:
    path = run / CHECKPOINT_FILE
    _overwrite_weight(path, load_torch(path))
    assert main(["evaluate", str(run)]) == 2
    assert "corrupted" in _one_line_error(capsys, "evaluate", path)
    assert main(["train", *FLAGS, "--out", str(run)]) == 2  # the resume refuses it too
    assert "corrupted" in _one_line_error(capsys, "train", path)
    assert not (run / DONE_FILE).exists()


def test_an_old_checkpoint_without_digest_loads_and_is_checked_for_nan(run: Path, capsys) -> None:
    path = run / CHECKPOINT_FILE
    state = load_torch(path)
    torch.save(state, path)  # the layout before digests: the state itself
    assert load_policy(run).frames == 1000
    _overwrite_weight(path, state)  # 0xFFFFFFFF is a NaN as float32
    with pytest.raises(CheckpointError, match="NaN or infinite values"):
        load_torch(path)
    assert main(["evaluate", str(run)]) == 2
    assert "NaN or infinite" in _one_line_error(capsys, "evaluate", path)


class _Exploit:
    def __reduce__(self) -> tuple:
        return (os.system, ("touch pwned",))


def _doctor(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "empty":
        path.write_bytes(b"")
    elif how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "not a zip":
        path.write_text("this is not a checkpoint\n")
    elif how == "wrong shape":
        state = load_torch(path)
        state["agents"][0]["q"] = torch.zeros(_weight(state).numel() + 7)
        save_torch(path, state)  # a valid digest: the shapes are what is wrong
    elif how == "malicious":
        buffer = io.BytesIO()
        torch.save({"frames": 1000, "agents": [_Exploit()]}, buffer)
        path.write_bytes(buffer.getvalue())


@pytest.mark.parametrize(
    ("how", "words"),
    [("empty", "not a readable checkpoint"), ("truncated", "not a readable checkpoint"),
     ("not a zip", "not a readable checkpoint"), ("wrong shape", "does not fit"),
     ("malicious", "refused: it holds Python objects")],
)  # fmt: skip
def test_unreadable_checkpoints_are_one_line_errors(
    run: Path, how: str, words: str, capsys, monkeypatch
) -> None:
    monkeypatch.chdir(run)
    path = run / CHECKPOINT_FILE
    _doctor(path, how)
    assert main(["evaluate", str(run)]) == 2
    assert words in _one_line_error(capsys, "evaluate", path)
    assert not (run / "pwned").exists()
