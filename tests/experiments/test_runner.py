"""The training loop: every method runs, runs are deterministic, resume equals no interruption."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from gvdn.experiments.config import build_config
from gvdn.experiments.methods import METHODS
from gvdn.experiments.policies import load_policy
from gvdn.experiments.runner import CHECKPOINT_FILE, DONE_FILE, METRICS_FILE, train

from ..conftest import DATA_DIR, requires_data


def _rows(run: Path) -> list[dict[str, str]]:
    with (run / METRICS_FILE).open() as f:
        return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in csv.DictReader(f)]


def _small(method: str, **kw: object) -> object:
    defaults = dict(method=method, house="house-I", frames=3000, eval_every=1000, eval_episodes=20,
                    data_dir=str(DATA_DIR))  # fmt: skip
    defaults.update(kw)
    return build_config(**defaults)


@requires_data
@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_trains_on_house_i(method: str, tmp_path: Path) -> None:
    run = train(_small(method), tmp_path / method)
    rows = _rows(run)
    assert [int(r["frames"]) for r in rows] == [0, 1000, 2000, 3000]
    # each row is an evaluation of 20 episodes, and the last one is the saved policy's
    assert all(float(r["success_rate"]) * 20 == round(float(r["success_rate"]) * 20) for r in rows)
    assert round(load_policy(run).evaluate().success_rate, 6) == float(rows[-1]["success_rate"])
    asks = sum(int(r["dialogs_in_window"]) for r in rows)
    assert (asks > 0) == (METHODS[method].dialog != "none")
    assert (run / DONE_FILE).exists() and (run / CHECKPOINT_FILE).exists()


@requires_data
@pytest.mark.parametrize("method", ["gvdn-d", "nav-rbd-a2c"])
def test_resumed_run_equals_uninterrupted_run(method: str, tmp_path: Path) -> None:
    config = _small(method, frames=4000)
    whole = train(config, tmp_path / "whole")
    part = tmp_path / "part"
    train(config, part, stop_after_evals=2)
    assert not (part / DONE_FILE).exists()
    assert len(_rows(part)) == 3
    train(config, part)
    assert _rows(part) == _rows(whole)


@requires_data
def test_same_seed_same_numbers_other_seed_other_numbers(tmp_path: Path) -> None:
    a = _rows(train(_small("gvdn-a", seed=1), tmp_path / "a"))
    b = _rows(train(_small("gvdn-a", seed=1), tmp_path / "b"))
    c = _rows(train(_small("gvdn-a", seed=2), tmp_path / "c"))
    assert a == b
    assert a != c


@requires_data
def test_killed_run_resumes_from_its_checkpoint(tmp_path: Path) -> None:
    """SIGKILL in the middle of a run, then the same command: same metrics as no kill."""
    args = ["--method", "nav-dqn", "--frames", "6000", "--eval-every", "1000", "--eval-episodes",
            "20", "--data-dir", str(DATA_DIR), "--no-progress"]  # fmt: skip
    whole = tmp_path / "whole"
    subprocess.run([sys.executable, "-m", "gvdn", "train", *args, "--out", str(whole)], check=True)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "gvdn", "train", *args, "--out", str(killed)])
    for _ in range(600):
        if (killed / METRICS_FILE).exists() and len(_rows(killed)) >= 3:
            break
        proc.poll()
        subprocess.run(["sleep", "0.05"])
    proc.kill()
    assert proc.wait() == -9  # killed, not finished
    assert not (killed / DONE_FILE).exists() and 3 <= len(_rows(killed)) < len(_rows(whole))
    subprocess.run([sys.executable, "-m", "gvdn", "train", *args, "--out", str(killed)], check=True)
    assert _rows(killed) == _rows(whole)


def test_changed_config_in_an_existing_run_dir_is_refused(tmp_path: Path) -> None:
    from gvdn.errors import ConfigError
    from gvdn.experiments.runner import prepare_run_dir

    prepare_run_dir(build_config(method="nav-dqn", house="procedural-0"), tmp_path)
    with pytest.raises(ConfigError, match=r"different config \(seed: 0 \(saved\) vs 4 \(given\)\)"):
        prepare_run_dir(build_config(method="nav-dqn", house="procedural-0", seed=4), tmp_path)


def test_a_failed_start_leaves_nothing_and_the_corrected_command_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gvdn.cli import main

    out = tmp_path / "new" / "run"
    args = ["train", "--method", "nav-dqn", "--frames", "200", "--eval-every", "100",
            "--eval-episodes", "2", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main([*args, "--house", "no-such-house"]) == 2
    assert "unknown house" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()  # no config.toml, no directory
    assert main([*args, "--house", "procedural-0"]) == 0
    assert (out / "done").exists()
    assert main([*args, "--house", "procedural-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "house: 'procedural-0' (saved) vs 'procedural-1' (given)" in err
    assert (out / "config.toml").exists()  # a real run is never touched


@requires_data
def test_a_killed_writes_temporary_files_are_removed_when_the_run_goes_on(tmp_path: Path) -> None:
    """kill -9 between an atomic write and its rename leaves ``.<name>.<random>.tmp``; the
    next start of the run removes those of the run's own files (and nothing else)."""
    config = _small("nav-dqn", frames=2000)
    run = train(config, tmp_path / "run", stop_after_evals=1)
    stale = [run / ".checkpoint.pt.pending.k9x2ab.tmp", run / ".metrics.csv.7yq1zz.tmp",
             run / ".config.toml.p0o9i8.tmp"]  # fmt: skip
    for path in stale:
        path.write_bytes(b"half a file")
    other = run / ".notes.txt.abc.tmp"  # not the run's: kept
    other.write_text("mine")
    train(config, run)
    assert not any(p.exists() for p in stale) and other.exists()
    assert (run / DONE_FILE).exists()


def test_train_says_it_resumes_and_a_larger_budget_continues_a_finished_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`gvdn train` names the frame it resumes from; ``--frames`` above a finished run's budget
    continues it (its rows kept as written, new rows up to the new budget, as SB3's
    ``learn(..., reset_num_timesteps=False)``); a budget below what it trained is refused."""
    from gvdn.cli import main

    out = tmp_path / "run"
    args = ["train", "--method", "nav-dqn", "--house", "procedural-0", "--eval-every", "100",
            "--eval-episodes", "2", "--out", str(out), "--no-progress"]  # fmt: skip
    train(build_config(method="nav-dqn", house="procedural-0", frames=400, eval_every=100, eval_episodes=2),
          out, stop_after_evals=2, tensorboard=False)  # fmt: skip
    assert main([*args, "--frames", "400"]) == 0
    assert f"resuming run {out} from 200 frames (budget 400)\n" in capsys.readouterr().out
    with (out / METRICS_FILE).open() as f:
        before = list(csv.DictReader(f))
    assert [int(r["frames"]) for r in before] == [0, 100, 200, 300, 400]
    assert main([*args, "--frames", "400"]) == 0
    assert f"run {out} is complete at 400 frames" in capsys.readouterr().out
    assert main([*args, "--frames", "600"]) == 0
    assert f"continuing finished run {out} from 400 frames to its new budget of 600\n" in capsys.readouterr().out
    with (out / METRICS_FILE).open() as f:
        after = list(csv.DictReader(f))
    assert after[: len(before)] == before  # every column, wall_seconds included
    assert [int(r["frames"]) for r in after] == [0, 100, 200, 300, 400, 500, 600]
    assert (out / DONE_FILE).read_text().strip() == "600" and "frames = 600" in (out / "config.toml").read_text()
    assert load_policy(out).frames == 600
    assert main([*args, "--frames", "300"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has trained 600 frames already" in err
    assert "frames = 600" in (out / "config.toml").read_text()  # the refused command changed nothing


@pytest.mark.parametrize(("method", "sets"), [("nav-dqn", ["dqn.lr=1e30", "dqn.learning_starts=40",
                                                         "dqn.update_every_episodes=1",
                                                         "dqn.batch_size=8"]),
                                             ("nav-a2c", ["a2c.lr=1e30"])])  # fmt: skip
def test_a_diverging_run_stops_with_exit_1_and_no_done(method: str, sets: list[str], tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """Issue 46, row 4: weights gone NaN are a one-line stop, not a finished run of blanks."""
    from gvdn.cli import main

    out = tmp_path / "run"
    status = main(["train", "--method", method, "--house", "procedural-0", "--frames", "200",
                   "--eval-every", "100", "--eval-episodes", "2", "--n-envs", "2", "--no-progress",
                   "--out", str(out), *[a for s in sets for a in ("--set", s)]])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert status == 1 and "\n" not in err and "diverged" in err and "NaN or infinite" in err, err
    assert not (out / DONE_FILE).exists() and not (out / "policy.pt").exists()
    assert [r["frames"] for r in _rows(out)] == ["0"]  # the rows before it, all finite
