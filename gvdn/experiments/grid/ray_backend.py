"""The ``ray`` backend: one Ray task per seed group, on a local Ray instance or a cluster.

A task's result files come back with its return value, so results reach the driver without a
shared filesystem. Ray is imported only here, and only when this backend is asked for.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gvdn.errors import ConfigError, DependencyNotInstalled
from gvdn.experiments.grid.plan import EventCallback, RunOutcome, _Job, _to_outcome, group_jobs
from gvdn.experiments.grid.poller import POLL_INTERVAL_S, _Poller
from gvdn.experiments.grid.worker import MAX_CRASHES, RUNNING_FILE, run_group
from gvdn.experiments.storage import atomic_write_text
from gvdn.world.files import METRICS_LIMIT, read_text


def import_ray() -> Any:
    """The ``ray`` module, or a one-line error with the install hint."""
    try:
        import ray  # deferred: Ray is an optional extra
    except ImportError:
        raise DependencyNotInstalled(
            "the ray backend needs Ray, which is not installed: pip install 'gvdn[ray]' "
            "(or pip install 'ray>=2.9')"
        ) from None
    return ray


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
            task.remote([j.config for j in g], [str(j.run_dir) for j in g], True): g for g in groups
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
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"could not start or join {where}: {why}") from None
    return True


def _check_reachable(address: str) -> None:
    """Fail fast on a ``host:port`` (or ``ray://host:port``) nobody listens at: ray.init would
    retry for minutes."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto", "local" and the like: Ray resolves those itself
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=3).close()
    except OSError as exc:
        raise ConfigError(f"no Ray cluster answers at {address}: {exc.strerror or exc}") from None


def _store_files(run_dir: Path, files: dict[str, str]) -> None:
    """Write a Ray task's result files where they differ (a cluster without shared storage)."""
    for name, text in files.items():
        path = run_dir / name
        if not path.exists() or read_text(path, METRICS_LIMIT, "run file") != text:
            atomic_write_text(path, text)
