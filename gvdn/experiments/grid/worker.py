"""The worker side of both backends: `run_group` trains one seed group in a worker (a pool
process or a Ray task) and returns plain dicts, never raising.

Nothing but files connects driver and workers: a worker marks the runs it trains with
`RUNNING_FILE`, so the runs of a worker that died are the ones whose marker it left behind,
and writes a failed run's traceback to `ERROR_FILE`.
"""

from __future__ import annotations

import contextlib
import os
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gvdn.experiments.grid.plan import _last_evaluation
from gvdn.experiments.layout import CONFIG_FILE, DONE_FILE, METRICS_FILE
from gvdn.experiments.locks import LockedError, directory_locks
from gvdn.experiments.runner import train_group
from gvdn.world.files import METRICS_LIMIT, read_text

if TYPE_CHECKING:
    from gvdn.experiments.config import ExperimentConfig

MAX_CRASHES = 2
"""a run whose worker process died this many times is given up"""
ERROR_FILE = "error.txt"
RUNNING_FILE = "running"
"""written by a worker when it starts a run, removed when the run returns or raises"""
COLLECTED_FILES = (CONFIG_FILE, METRICS_FILE, DONE_FILE)
"""what a Ray task sends back, so that results reach the driver without a shared filesystem"""


def run_group(
    configs: list[ExperimentConfig], run_dirs: list[str], collect: bool = False
) -> list[dict[str, Any]]:
    """Train one seed group (in a worker); return a plain dict per run, never raise.

    Args:
        configs: the runs of one (method, house) cell, one per seed.
        run_dirs: their directories.
        collect: also return each run's small result files (`COLLECTED_FILES`) for the driver.
    """
    paths = [Path(d) for d in run_dirs]
    started = time.perf_counter()
    status, error, trace = "trained", "", ""
    markers = [path / RUNNING_FILE for path in paths]
    try:
        # locked before the markers: another process's runs are never marked or unmarked here
        with directory_locks(paths, "training"):
            try:
                for path, marker in zip(paths, markers, strict=True):
                    marker.write_text(f"{os.getpid()}\n", encoding="utf-8")
                train_group(configs, paths)
            finally:
                for marker in markers:
                    marker.unlink(missing_ok=True)
    except LockedError as exc:  # not this worker's failure: no traceback file
        status, error = "failed", f"{type(exc).__name__}: {exc}".splitlines()[0]
    except Exception as exc:
        status, error = "failed", f"{type(exc).__name__}: {exc}".splitlines()[0]
        trace = traceback.format_exc()
    results = []
    for path in paths:
        result: dict[str, Any] = {"name": path.name, "status": status, "error": error}
        if trace:
            with contextlib.suppress(OSError):
                (path / ERROR_FILE).write_text(trace, encoding="utf-8")
        result["frames"], result["success_rate"] = _last_evaluation(path)
        result["wall_seconds"] = time.perf_counter() - started
        if collect:
            result["files"] = {
                name: read_text(path / name, METRICS_LIMIT, "run file")
                for name in COLLECTED_FILES
                if (path / name).exists()
            }
        results.append(result)
    return results
