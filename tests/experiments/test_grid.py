"""The reproduce grid: local pool, skip and resume, failures isolated, Ray = local, the CLI."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gvdn.cli import main
from gvdn.experiments.config import build_config
from gvdn.experiments.grid import (
    PAPER_FRAMES,
    DependencyNotInstalled,
    GridSpec,
    import_ray,
    paper_grid,
    plan_grid,
    quick_grid,
    run_grid,
)
from gvdn.experiments.runner import DONE_FILE, METRICS_FILE, train
from gvdn.provenance import source_commit
from gvdn.reporting.plots import plot_all
from gvdn.reporting.report import write_report

SEED = 0
HOUSE = "procedural-1-1x2x2"
TINY = GridSpec(methods=("nav-dqn", "gvdn-a"), houses=(HOUSE,), seeds=(0,), frames=2000,
                eval_every=1000, eval_episodes=10)  # fmt: skip


def _rows(run: Path) -> list[dict[str, str]]:
    with (run / METRICS_FILE).open() as f:
        return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in csv.DictReader(f)]


def test_paper_and_quick_grids() -> None:
    paper = paper_grid()
    assert (paper.size, paper.frames, paper.houses, paper.seeds) == (36, PAPER_FRAMES, ("house-I", "house-II"), (0, 1, 2))
    quick = quick_grid()
    assert (quick.size, quick.frames, quick.seeds, quick.eval_every, quick.eval_episodes) == (24, 100_000, (0, 1), 5000, 50)
    narrowed = quick_grid(methods=("gvdn-a",), frames=3000)
    assert (narrowed.size, narrowed.frames, narrowed.eval_episodes) == (2 * 2, 3000, 50)
    names = [f"{c.method}__{c.house}__{c.seed}" for c in TINY.configs()]
    assert names == [f"nav-dqn__{HOUSE}__0", f"gvdn-a__{HOUSE}__0"]


def test_local_grid_trains_then_skips_and_plots(tmp_path: Path) -> None:
    events: list[str] = []
    result = run_grid(TINY.configs(), tmp_path, workers=2, on_event=lambda e: events.append(e.kind))
    assert [o.status for o in result.outcomes] == ["trained", "trained"]
    for o in result.outcomes:  # each outcome reports its run's last evaluation
        last = _rows(tmp_path / o.name)[-1]
        assert o.frames == 2000 == int(last["frames"])
        assert o.success_rate == float(last["success_rate"])
    assert events.count("finished") == 2 and "progress" in events
    runs = sorted(p.name for p in tmp_path.iterdir())
    assert runs == [f"gvdn-a__{HOUSE}__0", f"nav-dqn__{HOUSE}__0"]
    assert all((tmp_path / r / DONE_FILE).exists() for r in runs)
    stamps = {r: (tmp_path / r / METRICS_FILE).stat().st_mtime_ns for r in runs}

    again = run_grid(TINY.configs(), tmp_path, workers=2)
    assert [o.status for o in again.outcomes] == ["skipped", "skipped"]
    assert again.wall_seconds < 5
    assert stamps == {r: (tmp_path / r / METRICS_FILE).stat().st_mtime_ns for r in runs}

    pngs = plot_all(tmp_path)
    assert {p.name for p in pngs} >= {"fig2_success_rate.png", "final_success.png", f"total_cost_{HOUSE}.png"}
    assert all(p.exists() and p.with_suffix(".pdf").exists() for p in pngs)
    report = write_report(tmp_path, figures=[str(p.relative_to(tmp_path)) for p in pngs]).read_text()
    assert "| GVDN-A |" in report and "| Nav-DQN |" in report


def test_grid_resumes_an_interrupted_run_to_the_same_numbers(tmp_path: Path) -> None:
    [config] = GridSpec(methods=("gvdn-a",), houses=(HOUSE,), seeds=(3,), frames=3000, eval_every=1000,
                        eval_episodes=10).configs()  # fmt: skip
    whole = train(config, tmp_path / "whole")
    grid = tmp_path / "grid"
    train(config, grid / f"gvdn-a__{HOUSE}__3", stop_after_evals=1)
    plan = plan_grid([config], grid)
    assert [j.frames_done for j in plan.jobs] == [1000]
    [outcome] = run_grid([config], grid, workers=1).outcomes
    assert outcome.status == "trained"
    assert _rows(grid / f"gvdn-a__{HOUSE}__3") == _rows(whole)


def test_a_failing_run_is_reported_and_the_others_finish(tmp_path: Path) -> None:
    good = build_config(method="nav-dqn", house=HOUSE, frames=1000, eval_every=500, eval_episodes=5)
    bad = build_config(method="nav-dqn", house="no-such-house", frames=1000, eval_every=500, eval_episodes=5)
    clash = tmp_path / f"gvdn-a__{HOUSE}__0"
    clash.mkdir()
    (clash / "config.toml").write_text('method = "gvdn-a"\nhouse = "%s"\nframes = 7\n' % HOUSE)
    other = build_config(method="gvdn-a", house=HOUSE, frames=1000, eval_every=500, eval_episodes=5)
    result = run_grid([good, bad, other], tmp_path, workers=2)
    status = {o.name: o for o in result.outcomes}
    assert status[f"nav-dqn__{HOUSE}__0"].status == "trained"
    failed = status["nav-dqn__no-such-house__0"]
    assert failed.status == "failed" and "no-such-house" in failed.error and "\n" not in failed.error
    assert "Traceback" in (tmp_path / "nav-dqn__no-such-house__0" / "error.txt").read_text()
    assert "different config" in status[clash.name].error
    assert len(result.failed) == 2


def test_reproduce_quick_narrowed_runs_plots_and_records(tmp_path: Path) -> None:
    out = tmp_path / "quick"
    args = ["reproduce", "--quick", "--out", str(out), "--methods", "nav-rbd-a2c", "gvdn-d", "--houses", HOUSE,
            "--frames", "2000", "--eval-every", "1000", "--eval-episodes", "10", "--no-progress"]  # fmt: skip
    proc = subprocess.run([sys.executable, "-m", "gvdn", *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "[4/4] gvdn-d" in proc.stdout and "final success rate" in proc.stdout
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(
        [f"{m}__{HOUSE}__{s}" for m in ("nav-rbd-a2c", "gvdn-d") for s in (0, 1)] + ["figures"])  # fmt: skip
    record = json.loads((out / "reproduce.json").read_text())["invocations"][-1]
    assert record["command"].startswith("gvdn reproduce --quick") and record["wall_seconds"] > 0
    assert record["runs"] == {"trained": 4, "skipped": 0, "failed": 0}
    assert record["commit"] == source_commit()  # every result file names the code that made it
    dialogs = json.loads((out / f"gvdn-d__{HOUSE}__0" / "dialogs.json").read_text())
    assert dialogs["commit"] == source_commit()
    assert (out / "figures" / "fig4_successful_dialogs.png").exists()
    report = (out / "RESULTS.md").read_text()
    assert "gvdn reproduce --quick" in report and "## The paper's claims, checked" in report
    # a second call skips everything and says so
    proc = subprocess.run([sys.executable, "-m", "gvdn", *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "4 complete" in proc.stdout and "4 skipped" in proc.stdout


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--houses", "no-such-house"], "no-such-house"),
        (["--address", "auto"], "--address needs --backend ray"),
        (["--frames", "1000", "--eval-every", "7"], "multiple of n_envs"),
    ],
)
def test_reproduce_bad_options_are_one_line_errors(argv: list[str], message: str, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    code = main(["reproduce", "--quick", "--out", str(tmp_path), "--methods", "nav-dqn", *argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err and err.count("\n") == 1


@pytest.mark.parametrize(("seeds", "message"), [("0", "names no seed"), ("1,1", "distinct seeds")])
def test_seed_lists_that_name_no_run_are_refused(seeds: str, message: str, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    with pytest.raises(SystemExit) as exit_:
        main(["reproduce", "--quick", "--out", str(tmp_path), "--seeds", seeds])
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert exit_.value.code == 2 and message in last and "--seeds" in last
    assert not any(tmp_path.iterdir())  # nothing trained, nothing written


def test_ray_missing_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(DependencyNotInstalled, match=r"pip install 'gvdn\[ray\]'"):
        import_ray()


def test_ray_backend_gives_the_same_metrics_as_local(tmp_path: Path) -> None:
    configs = TINY.configs()
    local = run_grid(configs, tmp_path / "local", backend="local", workers=2)
    ray = run_grid(configs, tmp_path / "ray", backend="ray", workers=2)
    assert [o.status for o in ray.outcomes] == ["trained", "trained"] == [o.status for o in local.outcomes]
    for o in local.outcomes:
        assert _rows(tmp_path / "ray" / o.name) == _rows(tmp_path / "local" / o.name)


def _unreachable_ray(tmp_path: Path) -> int:
    return main(["reproduce", "--backend", "ray", "--address", "127.0.0.1:1", "--out", str(tmp_path),
                 "--methods", "nav-dqn", "--houses", HOUSE, "--seeds", "1", "--frames", "1000"])  # fmt: skip


def test_unreachable_ray_cluster_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _unreachable_ray(tmp_path) == 2
    assert "no Ray cluster answers at 127.0.0.1:1" in capsys.readouterr().err


@pytest.mark.slow
def test_unreachable_ray_cluster_fails_within_seconds(tmp_path: Path) -> None:
    """A wall-clock check (machines differ): deselect with -m 'not slow'."""
    started = time.perf_counter()
    assert _unreachable_ray(tmp_path) == 2
    assert time.perf_counter() - started < 10


@pytest.mark.slow
def test_a_quick_narrowed_reproduce_takes_minutes_not_more(tmp_path: Path) -> None:
    """A wall-clock check (machines differ): deselect with -m 'not slow'."""
    args = ["reproduce", "--quick", "--out", str(tmp_path / "quick"), "--methods", "nav-rbd-a2c",
            "--houses", HOUSE, "--frames", "2000", "--eval-every", "1000", "--eval-episodes", "10",
            "--no-progress"]  # fmt: skip
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gvdn", *args], capture_output=True, text=True, timeout=300, check=True)
    assert time.perf_counter() - started < 120


def test_a_dead_worker_is_charged_to_the_groups_it_left_marked(tmp_path: Path) -> None:
    from gvdn.experiments.grid import RUNNING_FILE, group_jobs
    from gvdn.experiments.grid.local_backend import _after_crash
    from gvdn.experiments.grid.plan import _Job

    jobs = [_Job(c, tmp_path / c.method, c.method) for c in TINY.configs()]
    for job in jobs:
        job.run_dir.mkdir()
    groups = group_jobs(jobs)
    assert groups == [[jobs[0]], [jobs[1]]]  # one seed group per method
    (jobs[0].run_dir / RUNNING_FILE).write_text("123\n")
    crashes: dict[str, int] = {}
    finished: list[object] = []
    assert _after_crash(groups, crashes, finished.append) == groups  # first death: both again
    assert crashes == {"nav-dqn": 1}
    again = _after_crash(groups, crashes, finished.append)  # the same group dies again: given up
    assert again == [groups[1]] and [o.status for o in finished] == ["failed"]
    assert "died" in finished[0].error


@given(st.lists(st.integers(0, 30), min_size=1, max_size=8, unique=True))
def test_a_recorded_seed_list_reads_back_as_the_same_seeds(seeds: list[int]) -> None:
    """reproduce.json records --seeds as text; rerunning it must train the same seeds (seed 0
    alone was once recorded as `0`, which names no seed, and seed 3 alone as `3`, seeds 0-2)."""
    from gvdn.cli.common import seed_list, seed_text

    assert seed_list(seed_text(seeds)) == seeds


def test_a_recorded_seed_list_is_the_shortest_text() -> None:
    from gvdn.cli.common import seed_text

    assert seed_text([0]) == "1" and seed_text([3]) == "3-3" and seed_text([0, 1, 2]) == "3"


_DRIVER = """
import multiprocessing, os, sys, time
from concurrent.futures import ProcessPoolExecutor
from gvdn.experiments.grid.local_backend import _init_worker

def work(path):
    with open(path, "w") as f:
        f.write(str(os.getpid()))
    time.sleep(120)

if __name__ == "__main__":
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=ctx, initializer=_init_worker) as pool:
        pool.submit(work, sys.argv[1]).result()
"""


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs. Where /proc exists a zombie (exited, not yet reaped by its new
    parent) does not count; elsewhere (macOS) the new parent, launchd, reaps at once."""
    import os

    if not Path("/proc/self").exists():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(sys.platform == "win32", reason="Windows does not re-parent an orphan: "
                    "its getppid() keeps the dead driver's pid, so a worker cannot tell")
def test_a_worker_stops_when_its_driver_is_killed(tmp_path: Path) -> None:
    """SIGTERM to `gvdn reproduce` kills the driver alone; its pool worker must not train on
    (a resumed invocation would train the same runs beside it, into the same directories)."""
    import os
    import signal

    driver, pid_file = tmp_path / "driver.py", tmp_path / "worker.pid"
    driver.write_text(_DRIVER)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, str(driver), str(pid_file)], env=env)
    try:
        deadline = time.monotonic() + 60
        while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
            time.sleep(0.1)
        worker = int(pid_file.read_text())
        assert _alive(worker)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(worker)
    finally:
        proc.kill()
