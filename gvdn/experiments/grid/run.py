"""Which backend trains the grid: `check_backend` before any work, and `run_grid`, the entry
point that plans the grid, hands its runs to the local pool or to Ray and gathers the outcomes.

A run is a deterministic function of its config, so which backend ran it does not change a
single number of its metrics.csv.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from gvdn.errors import ConfigError
from gvdn.experiments.grid.local_backend import _run_local
from gvdn.experiments.grid.plan import (
    EventCallback,
    GridEvent,
    GridPlan,
    GridResult,
    RunOutcome,
    plan_grid,
)
from gvdn.experiments.grid.ray_backend import _check_reachable, _run_ray, import_ray
from gvdn.experiments.grid.spec import BACKENDS

if TYPE_CHECKING:
    from gvdn.experiments.config import ExperimentConfig

log = logging.getLogger("gvdn.experiments.grid")
"""the grid's logger, named as before the grid was split into modules"""



def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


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
        out: the grid directory; run ``r`` goes to ``out/config_run_name(r)``.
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
