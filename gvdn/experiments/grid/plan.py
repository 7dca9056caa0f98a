"""What a grid directory has left to do and how each run ended.

`plan_grid` sorts a grid's runs into complete (skipped), unusable (another config in the
directory) and to train, and `group_jobs` cuts the runs to train into seed groups;
`RunOutcome`, `GridResult` and `GridEvent` are what both backends report back.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gvdn.errors import GvdnError
from gvdn.experiments import layout
from gvdn.experiments.config import saved_config
from gvdn.experiments.runner import CONFIG_FILE, DONE_FILE, METRICS_FILE
from gvdn.experiments.storage import read_csv
from gvdn.world.files import CONFIG_LIMIT, parse_toml, read_text

if TYPE_CHECKING:
    from gvdn.experiments.config import ExperimentConfig


def config_run_name(config: ExperimentConfig) -> str:
    """The run directory's name: ``<method>__<house>__<seed>`` (`gvdn.experiments.layout`)."""
    return layout.run_name(config.method, config.house, config.seed)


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


# -- the plan --------------------------------------------------------------------------------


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
    out = Path(out)
    jobs, finished, names = [], [], []
    total = done_frames = 0
    for config in configs:
        name = config_run_name(config)
        run_dir = out / name
        names.append(name)
        total += config.frames
        saved = run_dir / CONFIG_FILE
        if saved.exists() and not same_experiment(saved, config):
            error = f"{run_dir} holds a run with a different config; use another --out or delete it"
            finished.append(_outcome(config, run_dir, "failed", error=error))
            continue
        frames, success = _last_evaluation(run_dir)
        if (run_dir / DONE_FILE).exists():
            skipped = _outcome(config, run_dir, "skipped", frames=frames, success_rate=success)
            finished.append(skipped)
            done_frames += config.frames
            continue
        jobs.append(_Job(config, run_dir, name, frames))
        done_frames += frames
    return GridPlan(jobs, finished, total, done_frames, names)


def same_experiment(saved: Path, config: ExperimentConfig) -> bool:
    """Whether a run directory's config.toml is this config, up to where the data lives
    (the rule of `gvdn.experiments.runner.prepare_run_dir`, but for the frame budget: only
    `gvdn train` grows a run's, a grid with another ``--frames`` is another config)."""
    try:
        other = saved_config(parse_toml(saved, read_text(saved, CONFIG_LIMIT, "TOML config")))
    except (tomllib.TOMLDecodeError, GvdnError):
        return False
    return replace(other, data_dir="") == replace(config, data_dir="")


def group_jobs(jobs: list[_Job]) -> list[list[_Job]]:
    """The runs to train, as seed groups: one per (method, house), seeds in order."""
    cells: dict[tuple[str, str], list[_Job]] = {}
    for job in jobs:
        cells.setdefault((job.config.method, job.config.house), []).append(job)
    return [sorted(group, key=lambda j: j.config.seed) for group in cells.values()]


def _last_evaluation(run_dir: Path) -> tuple[int, float]:
    """(frames, success rate) of a run directory's last metrics row, (0, nan) if none."""
    path = run_dir / METRICS_FILE
    if not path.exists():
        return 0, math.nan
    rows = read_csv(path)
    if not rows:
        return 0, math.nan
    return int(rows[-1]["frames"]), float(rows[-1]["success_rate"])


def _outcome(config: ExperimentConfig, run_dir: Path, status: str, **kw: Any) -> RunOutcome:
    name = config_run_name(config)
    return RunOutcome(name, config.method, config.house, config.seed, str(run_dir), status, **kw)


def _to_outcome(job: _Job, result: dict[str, Any]) -> RunOutcome:
    """A run's outcome from the plain dict a worker returned for it (`worker.run_group`)."""
    return _outcome(
        job.config,
        job.run_dir,
        result["status"],
        frames=int(result.get("frames", 0)),
        success_rate=float(result.get("success_rate", math.nan)),
        wall_seconds=float(result.get("wall_seconds", 0.0)),
        error=result.get("error", ""),
    )
