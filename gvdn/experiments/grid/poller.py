"""Progress needs no messages: the driver of either backend polls the unfinished runs'
``metrics.csv`` (rewritten at every evaluation) twice a second, so a dying worker cannot take
the progress display with it."""

from __future__ import annotations

from gvdn.experiments.grid.plan import EventCallback, GridEvent, _Job, _last_evaluation
from gvdn.experiments.runner import METRICS_FILE

POLL_INTERVAL_S = 0.5
"""how often the driver looks at the runs' metrics.csv"""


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
        for name, job in list(self.jobs.items()):
            try:
                stamp = (job.run_dir / METRICS_FILE).stat().st_mtime_ns
            except OSError:
                continue
            if self.stamps.get(name) != stamp:
                self.stamps[name] = stamp
                frames, _ = _last_evaluation(job.run_dir)
                self.emit(GridEvent("progress", name, frames))
