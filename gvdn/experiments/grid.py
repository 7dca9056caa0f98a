"""The experiment grid of `gvdn reproduce`: methods × houses × seeds, run locally or on Ray.

Each run trains into ``OUT/<method>__<house>__<seed>/``. The seeds of a (method, house) cell
train together as one seed group (docs/design.md §11; `gvdn.experiments.runner.train_group`), which
skips complete runs and resumes interrupted ones from their last checkpoint. A run is a
deterministic function of its config, so which backend ran it (a local process pool or a Ray
task) does not change a single number of its metrics.csv.

Progress needs no messages: the driver polls the unfinished runs' ``metrics.csv`` (rewritten at
every evaluation) twice a second, so a dying worker cannot take the progress display with it
and nothing but files connects driver and workers. A run that raises is reported (its
traceback goes to ``<run dir>/error.txt``) and the grid goes on; a worker process that dies
(killed, out of memory) is replaced and its run resumed from its checkpoint, once: the runs it
was training are the ones whose ``running`` marker it left behind.

This module imports no torch at the top: spawned workers set their thread limits first.
"""

from __future__ import annotations

import logging
import math
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gvdn.errors import ConfigError, DependencyNotInstalled, GvdnError
from gvdn.experiments import layout
from gvdn.experiments.layout import CONFIG_FILE, DONE_FILE, METRICS_FILE
from gvdn.experiments.methods import METHODS
from gvdn.world.loaders import HOUSE_SCANS

if TYPE_CHECKING:
    from gvdn.experiments.config import ExperimentConfig

log = logging.getLogger(__name__)

PAPER_HOUSES: tuple[str, ...] = tuple(HOUSE_SCANS)
"""house-I, house-II (`gvdn.world.loaders.HOUSE_SCANS`)"""
PAPER_SEEDS: tuple[int, ...] = (0, 1, 2)
PAPER_FRAMES = 1_750_000
"""navigation frames per run (paper §3.3)"""
QUICK_SEEDS: tuple[int, ...] = (0, 1)
QUICK_FRAMES = 100_000
"""a first look: ~6 % of the paper's budget; on 2 cores the 24 runs take about 3 minutes"""
QUICK_EVAL_EVERY = 5000
QUICK_EVAL_EPISODES = 50
"""half the paper's 100: evaluation is a third of a short run's time"""
BACKENDS = ("local", "ray")
POLL_INTERVAL_S = 0.5
"""how often the driver looks at the runs' metrics.csv"""
MAX_CRASHES = 2
"""a run whose worker process died this many times is given up"""
ERROR_FILE = "error.txt"
RUNNING_FILE = "running"
"""written by a worker when it starts a run, removed when the run returns or raises"""
COLLECTED_FILES = (CONFIG_FILE, METRICS_FILE, DONE_FILE)
"""what a Ray task sends back, so that results reach the driver without a shared filesystem"""


# -- the grid --------------------------------------------------------------------------------


@dataclass(frozen=True)
class GridSpec:
    """Which runs make up a grid; None leaves a run setting at its config default."""

    methods: tuple[str, ...] = tuple(METHODS)
    houses: tuple[str, ...] = PAPER_HOUSES
    seeds: tuple[int, ...] = PAPER_SEEDS
    frames: int = PAPER_FRAMES
    eval_every: int | None = None
    eval_episodes: int | None = None
    data_dir: str | None = None
    config_file: str | None = None
    """a TOML file applied to every run before the grid's own settings"""
    perception: str | None = None
    """a perception mode for every run (None: the config's)"""

    def configs(self) -> list[ExperimentConfig]:
        """One config per run, seed-major (every method and house of seed 0 comes first)."""
        from gvdn.experiments.config import build_config, perception_override

        _check_names(self.methods, "method", list(METHODS))
        if not self.houses or not self.seeds:
            raise ConfigError("the grid needs at least one house and one seed")
        return [
            build_config(
                self.config_file,
                method=method,
                house=house,
                seed=seed,
                frames=self.frames,
                eval_every=self.eval_every,
                eval_episodes=self.eval_episodes,
                data_dir=self.data_dir,
                task=perception_override(self.perception),
            )
            for seed in _unique(self.seeds)
            for house in _unique(self.houses)
            for method in _unique(self.methods)
        ]

    @property
    def size(self) -> int:
        """Number of runs."""
        return len(_unique(self.methods)) * len(_unique(self.houses)) * len(_unique(self.seeds))


def paper_grid(**overrides: Any) -> GridSpec:
    """The paper's grid: 6 methods × {house-I, house-II} × 3 seeds × 1.75 M frames."""
    return replace(GridSpec(), **{k: v for k, v in overrides.items() if v is not None})


def quick_grid(**overrides: Any) -> GridSpec:
    """A first look in a few minutes: every method and house, 2 seeds, 100 000 frames."""
    quick = GridSpec(
        seeds=QUICK_SEEDS,
        frames=QUICK_FRAMES,
        eval_every=QUICK_EVAL_EVERY,
        eval_episodes=QUICK_EVAL_EPISODES,
    )
    return replace(quick, **{k: v for k, v in overrides.items() if v is not None})


def _unique(items: Sequence[Any]) -> list[Any]:
    return list(dict.fromkeys(items))


def _check_names(given: Sequence[str], what: str, known: list[str]) -> None:
    if not given:
        raise ConfigError(f"the grid needs at least one {what}")
    for name in given:
        if name not in known:
            raise ConfigError(f"unknown {what} {name!r}: use {', '.join(known)}")


def run_name(config: ExperimentConfig) -> str:
    """The run directory's name: ``<method>__<house>__<seed>`` (`gvdn.experiments.layout`)."""
    return layout.run_name(config.method, config.house, config.seed)


def check_houses(houses: Sequence[str], data_dir: str | None) -> None:
    """Load every house once, so a bad name or missing data fails before any worker starts.

    A multi-house run's ``house`` is its houses joined by commas (``A,B,C``); each is checked.
    """
    from gvdn.envs.setup import resolve_house

    names = [name.strip() for house in houses for name in house.split(",")]
    for name in _unique(names):
        resolve_house(name, data_dir or None)


# -- outcomes and events -------------------------------------------------------------------


@dataclass
class RunOutcome:
    """How one run of the grid ended in this invocation."""

    name: str
    method: str
    house: str
    seed: int
    run_dir: str
    status: str
    """``trained`` (now complete), ``skipped`` (was complete) or ``failed``"""
    frames: int = 0
    success_rate: float = math.nan
    """the last evaluation's success rate"""
    wall_seconds: float = 0.0
    """time spent on it in this invocation"""
    error: str = ""


@dataclass
class GridResult:
    """Every run's outcome and the grid's wall time."""

    outcomes: list[RunOutcome]
    wall_seconds: float
    backend: str
    workers: int

    @property
    def failed(self) -> list[RunOutcome]:
        """The runs that failed."""
        return [o for o in self.outcomes if o.status == "failed"]

    def counts(self) -> dict[str, int]:
        """Runs per status."""
        out = {"trained": 0, "skipped": 0, "failed": 0}
        for o in self.outcomes:
            out[o.status] += 1
        return out


@dataclass(frozen=True)
class GridEvent:
    """What the driver tells its display: a run's progress, or a run's end."""

    kind: str
    """``progress`` (frames of ``name`` so far) or ``finished`` (``outcome`` is set)"""
    name: str
    frames: int = 0
    outcome: RunOutcome | None = None


EventCallback = Callable[[GridEvent], None]


@dataclass
class _Job:
    config: ExperimentConfig
    run_dir: Path
    name: str
    frames_done: int = 0


@dataclass
class GridPlan:
    """The runs to train, the runs already complete (or unusable), and the frame totals."""

    jobs: list[_Job]
    finished: list[RunOutcome]
    total_frames: int
    frames_done: int
    names: list[str] = field(default_factory=list)


def plan_grid(configs: Sequence[ExperimentConfig], out: str | Path) -> GridPlan:
    """Sort runs into complete (skipped), unusable (another config in the dir) and to train."""
    from gvdn.experiments.runner import CONFIG_FILE, DONE_FILE

    out = Path(out)
    jobs, finished, names = [], [], []
    total = done_frames = 0
    for config in configs:
        name = run_name(config)
        run_dir = out / name
        names.append(name)
        total += config.frames
        saved = run_dir / CONFIG_FILE
        if saved.exists() and not same_experiment(saved, config):
            finished.append(
                _outcome(config, run_dir, "failed", error=f"{run_dir} holds a run with a different "
                         "config; use another --out or delete it")  # fmt: skip
            )
            continue
        frames, success = _last_evaluation(run_dir)
        if (run_dir / DONE_FILE).exists():
            finished.append(_outcome(config, run_dir, "skipped", frames=frames, success_rate=success))
            done_frames += config.frames
            continue
        jobs.append(_Job(config, run_dir, name, frames))
        done_frames += frames
    return GridPlan(jobs, finished, total, done_frames, names)


def same_experiment(saved: Path, config: ExperimentConfig) -> bool:
    """Whether a run directory's config.toml is this config, up to where the data lives
    (the rule of `gvdn.experiments.runner.prepare_run_dir`)."""
    import tomllib

    from gvdn.experiments.config import saved_config

    try:
        other = saved_config(tomllib.loads(saved.read_text(encoding="utf-8")))
    except (tomllib.TOMLDecodeError, GvdnError):
        return False
    return replace(other, data_dir="") == replace(config, data_dir="")


def _last_evaluation(run_dir: Path) -> tuple[int, float]:
    """(frames, success rate) of a run directory's last metrics row, (0, nan) if none."""
    from gvdn.experiments.runner import METRICS_FILE
    from gvdn.experiments.storage import read_csv

    path = run_dir / METRICS_FILE
    if not path.exists():
        return 0, math.nan
    rows = read_csv(path)
    if not rows:
        return 0, math.nan
    return int(rows[-1]["frames"]), float(rows[-1]["success_rate"])


def _outcome(config: ExperimentConfig, run_dir: Path, status: str, **kw: Any) -> RunOutcome:
    return RunOutcome(run_name(config), config.method, config.house, config.seed, str(run_dir), status, **kw)


# -- running ---------------------------------------------------------------------------------


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def run_grid(
    configs: Sequence[ExperimentConfig],
    out: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    on_event: EventCallback | None = None,
    plan: GridPlan | None = None,
) -> GridResult:
    """Train every run of the grid into ``out`` (complete runs are skipped, others resumed).

    Args:
        configs: the runs (see `GridSpec.configs`).
        out: the grid directory; run ``r`` goes to ``out/run_name(r)``.
        backend: ``local`` (a process pool) or ``ray`` (one Ray task per seed group).
        workers: processes (local) or CPUs of the local Ray instance; default: the cores.
        address: a Ray cluster to join (``ray`` only); default: start a local instance.
        on_event: called with every progress and finished event, in the driver process.
        plan: a `plan_grid` result for these configs (computed when not given).

    Returns:
        Every run's outcome; failed runs are in ``result.failed``, the grid itself never raises
        because of one run.
    """
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}: use {' or '.join(BACKENDS)}")
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    started = time.perf_counter()
    Path(out).mkdir(parents=True, exist_ok=True)
    plan = plan or plan_grid(configs, out)
    emit = on_event or (lambda event: None)
    outcomes = {o.name: o for o in plan.finished}
    for o in plan.finished:
        emit(GridEvent("finished", o.name, o.frames, o))
    n_workers = workers or default_workers()

    def finish(outcome: RunOutcome) -> None:
        outcomes[outcome.name] = outcome
        if outcome.status == "failed":
            log.warning("%s failed: %s", outcome.name, outcome.error)
        emit(GridEvent("finished", outcome.name, outcome.frames, outcome))

    if plan.jobs:
        if backend == "local":
            _run_local(plan.jobs, min(n_workers, len(plan.jobs)), emit, finish)
        else:
            _run_ray(plan.jobs, n_workers, address, emit, finish)
    ordered = [outcomes[name] for name in plan.names if name in outcomes]
    return GridResult(ordered, time.perf_counter() - started, backend, n_workers)


# -- the worker side -------------------------------------------------------------------------


def _init_worker() -> None:
    """One thread per worker process: the pool already uses every core."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"


def run_group(
    configs: list[ExperimentConfig], run_dirs: list[str], collect: bool = False
) -> list[dict[str, Any]]:
    """Train one seed group (in a worker); return a plain dict per run, never raise.

    Args:
        configs: the runs of one (method, house) cell, one per seed.
        run_dirs: their directories.
        collect: also return each run's small result files (`COLLECTED_FILES`) for the driver.
    """
    from gvdn.experiments.runner import train_group

    paths = [Path(d) for d in run_dirs]
    started = time.perf_counter()
    status, error, trace = "trained", "", ""
    markers = [path / RUNNING_FILE for path in paths]
    try:
        for path, marker in zip(paths, markers, strict=True):
            path.mkdir(parents=True, exist_ok=True)
            marker.write_text(f"{os.getpid()}\n", encoding="utf-8")
        train_group(configs, paths)
    except Exception as exc:
        status, error = "failed", f"{type(exc).__name__}: {exc}".splitlines()[0]
        trace = traceback.format_exc()
    finally:
        for marker in markers:
            marker.unlink(missing_ok=True)
    results = []
    for path in paths:
        result: dict[str, Any] = {"name": path.name, "status": status, "error": error}
        if trace:
            try:
                (path / ERROR_FILE).write_text(trace, encoding="utf-8")
            except OSError:
                pass
        result["frames"], result["success_rate"] = _last_evaluation(path)
        result["wall_seconds"] = time.perf_counter() - started
        if collect:
            result["files"] = {
                name: (path / name).read_text(encoding="utf-8")
                for name in COLLECTED_FILES
                if (path / name).exists()
            }
        results.append(result)
    return results


def group_jobs(jobs: list[_Job]) -> list[list[_Job]]:
    """The runs to train, as seed groups: one per (method, house), seeds in order."""
    cells: dict[tuple[str, str], list[_Job]] = {}
    for job in jobs:
        cells.setdefault((job.config.method, job.config.house), []).append(job)
    return [sorted(group, key=lambda j: j.config.seed) for group in cells.values()]


def _to_outcome(job: _Job, result: dict[str, Any]) -> RunOutcome:
    return _outcome(
        job.config,
        job.run_dir,
        result["status"],
        frames=int(result.get("frames", 0)),
        success_rate=float(result.get("success_rate", math.nan)),
        wall_seconds=float(result.get("wall_seconds", 0.0)),
        error=result.get("error", ""),
    )


class _Poller:
    """Progress events from the unfinished runs' metrics.csv files (read when they change)."""

    def __init__(self, jobs: list[_Job], emit: EventCallback) -> None:
        self.emit = emit
        self.jobs = {job.name: job for job in jobs}
        self.stamps: dict[str, int] = {}

    def done(self, name: str) -> None:
        """Stop watching a finished run."""
        self.jobs.pop(name, None)

    def poll(self) -> None:
        """Emit a progress event for every run whose metrics.csv changed."""
        from gvdn.experiments.runner import METRICS_FILE

        for name, job in list(self.jobs.items()):
            try:
                stamp = (job.run_dir / METRICS_FILE).stat().st_mtime_ns
            except OSError:
                continue
            if self.stamps.get(name) != stamp:
                self.stamps[name] = stamp
                frames, _ = _last_evaluation(job.run_dir)
                self.emit(GridEvent("progress", name, frames))


# -- local backend ---------------------------------------------------------------------------


def _run_local(
    jobs: list[_Job], workers: int, emit: EventCallback, finish: Callable[[RunOutcome], None]
) -> None:
    """A spawn-context process pool, one task per seed group; a pool broken by a dying worker
    is rebuilt."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    crashes: dict[str, int] = {}
    poller = _Poller(jobs, emit)
    remaining = group_jobs(jobs)
    while remaining:
        for group in remaining:  # markers of an earlier, interrupted invocation
            for job in group:
                (job.run_dir / RUNNING_FILE).unlink(missing_ok=True)
        left = _pool_round(remaining, workers, ctx, poller, finish)
        if not left:
            return
        remaining = _after_crash(left, crashes, finish)


def _pool_round(
    groups: list[list[_Job]], workers: int, ctx: Any, poller: _Poller,
    finish: Callable[[RunOutcome], None],
) -> list[list[_Job]]:  # fmt: skip
    """Run groups in one pool; return those cut short by a broken pool (a worker died)."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    broken: list[list[_Job]] = []
    with ProcessPoolExecutor(min(workers, len(groups)), mp_context=ctx, initializer=_init_worker) as pool:
        futures = {
            pool.submit(run_group, [j.config for j in g], [str(j.run_dir) for j in g]): g
            for g in groups
        }
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=POLL_INTERVAL_S, return_when=FIRST_COMPLETED)
            poller.poll()
            for future in done:
                group = futures[future]
                try:
                    results = future.result()
                except BrokenProcessPool:
                    broken.append(group)
                    continue
                except Exception as exc:  # e.g. the config could not be sent to the worker
                    error = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
                    results = [error] * len(group)
                for job, result in zip(group, results, strict=True):
                    poller.done(job.name)
                    finish(_to_outcome(job, result))
    return broken


def _after_crash(
    left: list[list[_Job]], crashes: dict[str, int], finish: Callable[[RunOutcome], None]
) -> list[list[_Job]]:
    """Charge a crash to the groups whose worker died (their markers are left); give up on
    repeats."""
    running = [g for g in left if any((j.run_dir / RUNNING_FILE).exists() for j in g)] or left
    again = []
    for group in left:
        key = group[0].name
        if group in running:
            crashes[key] = crashes.get(key, 0) + 1
        if crashes.get(key, 0) >= MAX_CRASHES:
            for job in group:
                frames, success = _last_evaluation(job.run_dir)
                finish(_outcome(job.config, job.run_dir, "failed", frames=frames, success_rate=success,
                                error=f"its worker process died (killed or crashed) {MAX_CRASHES} times"))  # fmt: skip
        else:
            again.append(group)
    names = ", ".join(j.name for g in running for j in g)
    log.warning("a worker process died while training %s; %d groups left to go", names, len(again))
    return again


# -- Ray backend -----------------------------------------------------------------------------


def import_ray() -> Any:
    """The ``ray`` module, or a one-line error with the install hint."""
    try:
        import ray
    except ImportError:
        raise DependencyNotInstalled(
            "the ray backend needs Ray, which is not installed: pip install 'gvdn[ray]' "
            "(or pip install 'ray>=2.9')"
        ) from None
    return ray


def check_backend(backend: str, address: str | None = None) -> None:
    """Fail before any work if the backend cannot run: unknown, Ray missing, cluster unreachable."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}: use {' or '.join(BACKENDS)}")
    if address and backend != "ray":
        raise ConfigError("an address needs the ray backend")
    if backend == "ray":
        import_ray()
        if address:
            _check_reachable(address)


def _run_ray(
    jobs: list[_Job],
    workers: int,
    address: str | None,
    emit: EventCallback,
    finish: Callable[[RunOutcome], None],
) -> None:
    """One Ray task per run; its result files come back with the task's return value."""
    ray = import_ray()
    own = _init_ray(ray, workers, address)
    for job in jobs:
        (job.run_dir / RUNNING_FILE).unlink(missing_ok=True)
    try:
        task = ray.remote(num_cpus=1, max_retries=MAX_CRASHES - 1)(run_group)
        groups = group_jobs(jobs)
        refs = {
            task.remote([j.config for j in g], [str(j.run_dir) for j in g], True): g
            for g in groups
        }
        poller = _Poller(jobs, emit)  # sees progress where --out is shared with the workers
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=len(pending), timeout=POLL_INTERVAL_S)
            poller.poll()
            for ref in done:
                group = refs[ref]
                try:
                    results = ray.get(ref)
                except Exception as exc:  # the task's worker died more often than max_retries
                    error = f"{type(exc).__name__}: {exc}".splitlines()[0]
                    results = [{"status": "failed", "error": error}] * len(group)
                for job, result in zip(group, results, strict=True):
                    _store_files(job.run_dir, dict(result).pop("files", {}))
                    poller.done(job.name)
                    finish(_to_outcome(job, result))
    finally:
        if own:
            ray.shutdown()


def _init_ray(ray: Any, workers: int, address: str | None) -> bool:
    """Join ``address`` or start a local instance; return whether we started it."""
    if ray.is_initialized():
        return False
    env = {k: os.environ[k] for k in ("GVDN_DATA_DIR",) if k in os.environ}
    kwargs: dict[str, Any] = {"logging_level": logging.WARNING, "configure_logging": True}
    if env:
        kwargs["runtime_env"] = {"env_vars": env}
    if address:
        _check_reachable(address)
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, **kwargs)
    except Exception as exc:
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise ConfigError(f"could not start or join {where}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    return True


def _check_reachable(address: str) -> None:
    """Fail fast on a ``host:port`` (or ``ray://host:port``) nobody listens at: ray.init would
    retry for minutes."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto", "local" and the like: Ray resolves those itself
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=3).close()
    except OSError as exc:
        raise ConfigError(f"no Ray cluster answers at {address}: {exc.strerror or exc}") from None


def _store_files(run_dir: Path, files: dict[str, str]) -> None:
    """Write a Ray task's result files where they differ (a cluster without shared storage)."""
    from gvdn.experiments.storage import atomic_write_text

    for name, text in files.items():
        path = run_dir / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            atomic_write_text(path, text)
