"""A progress bar for runs: frames/s, latest success rate, ETA (tqdm), throttled."""

from __future__ import annotations

import sys
from types import TracebackType
from typing import Any

from tqdm import tqdm

from gvdn.experiments.config import ExperimentConfig


class RunProgress:
    """Context manager whose `update(frames, row)` drives a tqdm bar (every ~0.2 s); for a seed
    group the frames are each seed's and the success rate the first seed's."""

    def __init__(self, config: ExperimentConfig, enabled: bool = True, seeds: int = 1) -> None:
        self.config = config
        self.seeds = seeds
        self.enabled = enabled
        self.bar: tqdm | None = None
        self.last_frames = 0
        self.success = float("nan")

    def __enter__(self) -> RunProgress:
        return self

    def _open(self, frames: int) -> None:
        """Draw the bar at the first step, not before: an error while the run is set up
        (a bad house, a checkpoint that does not fit) must not follow a 0 % bar. It starts
        where that step is, so a resumed run's bar starts at its frames (`gvdn train` has said
        "resuming run X from N frames") and its rate and ETA count this process's frames only."""
        if self.enabled and self.bar is None:
            self.last_frames = frames
            self.bar = tqdm(
                total=self.config.frames,
                initial=frames,
                desc=f"{self.config.method} {self.config.house} "
                + (f"seed {self.config.seed}" if self.seeds == 1 else f"{self.seeds} seeds"),
                unit="frame",
                unit_scale=True,
                mininterval=0.5,
                file=sys.stderr,
                dynamic_ncols=True,
            )

    def update(self, frames: int, row: dict[str, Any] | None) -> None:
        """Advance to ``frames``; show the latest evaluation's success rate."""
        self._open(frames)
        if self.bar is None:
            return
        if frames < self.last_frames:  # resumed
            self.last_frames = 0
        if row is not None:
            self.success = float(row["success_rate"])
            self.bar.set_postfix(success=f"{self.success:.2f}", refresh=False)
        if frames - self.last_frames >= 2000 or row is not None:
            self.bar.update(frames - self.last_frames)
            self.last_frames = frames

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self.bar is not None:
            self.bar.close()
