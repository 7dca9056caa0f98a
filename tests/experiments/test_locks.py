"""Issue 30, row 4: one process at a time trains into a run directory or publishes a tree."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from gvdn.cli import main
from gvdn.experiments.grid.worker import run_group
from gvdn.experiments.locks import directory_lock


def _holding(directory: Path) -> subprocess.Popen:
    """Another process that holds ``directory``'s lock until its stdin closes."""
    code = ("import sys; from pathlib import Path; from gvdn.experiments.locks import directory_lock\n"
            f"with directory_lock(Path({str(directory)!r})):\n"
            "    print('locked', flush=True); sys.stdin.read()")  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})  # fmt: skip
    assert proc.stdout.readline().strip() == "locked"
    return proc


@pytest.fixture
def holder(tmp_path: Path):
    run = tmp_path / "run"
    proc = _holding(run)
    yield run, proc.pid
    proc.stdin.close()
    proc.wait(timeout=30)


def test_a_second_train_into_one_out_exits_2_naming_the_pid(holder, capsys) -> None:
    run, pid = holder
    status = main(["train", "--out", str(run), "--frames", "10", "--eval-every", "10",
                   "--no-progress"])  # fmt: skip
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert f"process PID {pid} holds" in err and "\n" not in err
    assert not (run / "metrics.csv").exists()


def test_a_reproduce_worker_refuses_a_locked_run_and_leaves_its_marker_alone(holder) -> None:
    from gvdn.experiments.config import build_config

    run, pid = holder
    (run / "running").write_text(f"{pid}\n")  # the holder's marker
    [result] = run_group([build_config(frames=10, eval_every=10)], [str(run)])
    assert result["status"] == "failed" and f"PID {pid}" in result["error"]
    assert (run / "running").read_text() == f"{pid}\n" and not (run / "error.txt").exists()


def test_plot_publish_is_locked(holder, tmp_path: Path, capsys) -> None:
    tree, pid = holder
    grid = tmp_path / "grid"
    grid.mkdir()
    assert main(["plot", str(grid), "--publish", str(tree)]) == 2
    assert f"PID {pid}" in capsys.readouterr().err


def test_the_lock_is_reentrant_and_released(tmp_path: Path) -> None:
    with directory_lock(tmp_path), directory_lock(tmp_path):
        pass
    with directory_lock(tmp_path):  # released: it can be taken again
        pass


def test_a_dead_holder_leaves_no_lock(tmp_path: Path) -> None:
    proc = _holding(tmp_path)
    proc.kill()
    proc.wait(timeout=30)
    with directory_lock(tmp_path):  # the kernel dropped the flock with the process
        pass


# -- issue 46, rows 1, 12 and 14: the lock file is never followed; a failed start leaves nothing

_TRAIN = ["train", "--method", "nav-dqn", "--house", "procedural-0", "--frames", "200",
          "--eval-every", "100", "--eval-episodes", "2", "--n-envs", "2", "--no-progress"]  # fmt: skip


def _refused(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


@pytest.mark.parametrize("command", ["train", "publish"])
def test_a_symlinked_lock_file_is_refused_and_its_target_untouched(command: str, tmp_path: Path,
                                                                   capsys) -> None:  # fmt: skip
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    run = tmp_path / "R"
    run.mkdir()
    (run / ".gvdn.lock").symlink_to(victim)
    if command == "train":
        argv = [*_TRAIN, "--out", str(run)]
    else:
        (tmp_path / "grid").mkdir()
        argv = ["plot", str(tmp_path / "grid"), "--publish", str(run)]
    err = _refused(argv, capsys)
    assert "a symbolic link" in err and ".gvdn.lock" in err
    assert victim.read_text() == "precious\n"
    assert (run / ".gvdn.lock").is_symlink() and sorted(p.name for p in run.iterdir()) == [".gvdn.lock"]


def test_a_fifo_lock_file_is_refused_in_one_line(tmp_path: Path, capsys) -> None:
    run = tmp_path / "R"
    run.mkdir()
    os.mkfifo(run / ".gvdn.lock")
    assert "a FIFO" in _refused([*_TRAIN, "--out", str(run)], capsys)


def test_a_device_lock_file_is_refused_without_opening_it(tmp_path: Path) -> None:
    from gvdn.errors import ConfigError

    run = tmp_path / "R"
    run.mkdir()
    try:
        os.mknod(run / ".gvdn.lock", 0o600 | stat.S_IFCHR, os.makedev(1, 3))  # /dev/null's
    except PermissionError:
        pytest.skip("mknod needs privileges")
    with pytest.raises(ConfigError, match="a character device"), directory_lock(run):
        pass


@pytest.mark.parametrize("existing", [False, True])
def test_a_start_failing_under_the_lock_leaves_no_lock_file_nor_directory(
    existing: bool, tmp_path: Path, monkeypatch, capsys
) -> None:
    from gvdn.errors import ConfigError
    from gvdn.experiments import runner

    def broken(configs: object) -> None:
        raise ConfigError("the trainer cannot be built")

    run = tmp_path / "new" / "R"
    if existing:
        run.mkdir(parents=True)
    monkeypatch.setattr(runner, "GroupTrainer", broken)
    assert "cannot be built" in _refused([*_TRAIN, "--out", str(run)], capsys)
    if existing:
        assert run.is_dir() and not any(run.iterdir())  # the user's directory, as it was
    else:
        assert not (tmp_path / "new").exists()


def test_sigterm_during_start_up_leaves_nothing_and_the_corrected_command_runs(
    tmp_path: Path, capsys
) -> None:
    run = tmp_path / "R"
    code = ("import os, signal, sys\nfrom gvdn.experiments import runner\n"
            "def killed(configs): os.kill(os.getpid(), signal.SIGTERM)\n"
            "runner.GroupTrainer = killed\nfrom gvdn.cli import main\n"
            "sys.exit(main(sys.argv[1:]))")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, *_TRAIN, "--out", str(run)],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})  # fmt: skip
    assert proc.returncode in (143, -15), proc.stderr
    assert not run.exists()  # no config.toml to refuse the next command with
    corrected = [*_TRAIN, "--out", str(run), "--set", "dqn.lr=0.001"]
    assert main(corrected) == 0 and (run / "done").exists()
