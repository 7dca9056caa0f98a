"""The ``local`` backend: a spawn-context process pool, one task per seed group.

A worker process that dies (killed, out of memory) breaks the pool; the pool is rebuilt and
the groups it was training (their `RUNNING_FILE` markers are left) are resumed from their
checkpoints, until a group's worker has died `MAX_CRASHES` times. A worker whose driver is gone
(`gvdn reproduce` killed by SIGTERM or SIGKILL, which runs no cleanup) stops within a second
instead of training on unseen: a resumed invocation would otherwise train the same runs twice,
into the same directories, at once. (Not on Windows, which does not re-parent an orphan.)
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from gvdn.experiments.grid.plan import (
    EventCallback,
    RunOutcome,
    _Job,
    _last_evaluation,
    _outcome,
    _to_outcome,
    group_jobs,
)
from gvdn.experiments.grid.poller import POLL_INTERVAL_S, _Poller
from gvdn.experiments.grid.worker import MAX_CRASHES, RUNNING_FILE, run_group

log = logging.getLogger("gvdn.experiments.grid")
"""the grid's logger, named as before the grid was split into modules"""


PARENT_POLL_S = 1.0
"""how often a worker checks that the driver that started it is alive"""


def _init_worker() -> None:
    """One thread per worker process (the pool already uses every core), and the worker's life
    tied to its driver's."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"
    _exit_with_parent(os.getppid())


def _exit_with_parent(parent: int) -> None:
    """Exit this process as soon as ``parent`` is no longer its parent (it died and the process
    was re-parented). Checkpoints are written atomically, so what the worker was training
    resumes from its last checkpoint, as after any kill."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="gvdn-exit-with-parent", daemon=True).start()


def _run_local(
    jobs: list[_Job], workers: int, emit: EventCallback, finish: Callable[[RunOutcome], None]
) -> None:
    """A spawn-context process pool, one task per seed group; a pool broken by a dying worker
    is rebuilt."""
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
    groups: list[list[_Job]],
    workers: int,
    ctx: Any,
    poller: _Poller,
    finish: Callable[[RunOutcome], None],
) -> list[list[_Job]]:
    """Run groups in one pool; return those cut short by a broken pool (a worker died)."""
    broken: list[list[_Job]] = []
    n_processes = min(workers, len(groups))
    with ProcessPoolExecutor(n_processes, mp_context=ctx, initializer=_init_worker) as pool:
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
            error = f"its worker process died (killed or crashed) {MAX_CRASHES} times"
            for job in group:
                frames, success = _last_evaluation(job.run_dir)
                outcome = _outcome(
                    job.config,
                    job.run_dir,
                    "failed",
                    frames=frames,
                    success_rate=success,
                    error=error,
                )
                finish(outcome)
        else:
            again.append(group)
    names = ", ".join(j.name for g in running for j in g)
    log.warning("a worker process died while training %s; %d groups left to go", names, len(again))
    return again
