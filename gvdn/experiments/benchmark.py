"""Training throughput: frames per second of each method's training loop, on one core.

A measurement trains a fresh run for ``frames`` frames exactly as `gvdn train` does (the same
defaults, evaluations every ``eval_every`` frames included) and divides by the wall time; the
time spent in evaluations is also reported separately. Full 1.75 M-frame runs are timed by
the grid (``wall_seconds`` in each run's metrics.csv).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from gvdn.experiments.config import build_config
from gvdn.experiments.methods import METHODS
from gvdn.experiments.runner import Trainer

DEFAULT_TRAIN_HOUSE = "house-I"
DEFAULT_TRAIN_FRAMES = 100_000


def training_frames_per_s(
    method: str, house: str, frames: int, data_dir: str | None = None, seed: int = 0
) -> dict[str, Any]:
    """Train one method for ``frames`` frames (full-run defaults); return its throughput."""
    config = build_config(method=method, house=house, seed=seed, data_dir=data_dir)
    trainer = Trainer(config)
    evaluating = 0.0
    start = time.perf_counter()
    while trainer.frames < frames:
        trainer.train_step()
        if trainer.frames % config.eval_every == 0:
            t = time.perf_counter()
            trainer.record_evaluation()
            evaluating += time.perf_counter() - t
    elapsed = time.perf_counter() - start
    return {
        "method": method,
        "frames_per_s": round(trainer.frames / elapsed, 1),
        "train_only_frames_per_s": round(trainer.frames / (elapsed - evaluating), 1),
        "evaluation_seconds": round(evaluating, 3),
        "frames": trainer.frames,
    }


def training_benchmark(
    house: str = DEFAULT_TRAIN_HOUSE,
    frames: int = DEFAULT_TRAIN_FRAMES,
    methods: Sequence[str] | None = None,
    data_dir: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """``{"house", "train": [{"method", "frames_per_s", ...}]}`` for each method."""
    out = []
    for method in methods or METHODS:
        if progress is not None:
            progress(f"training {method} for {frames} frames")
        out.append(training_frames_per_s(method, house, frames, data_dir))
    return {"house": house, "frames": frames, "train": out}
