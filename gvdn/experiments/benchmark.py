"""Training throughput: frames per second of each method's training loop, on one core.

A measurement trains fresh runs for ``frames`` frames per seed exactly as `gvdn train` does
(the same defaults, evaluations every ``eval_every`` frames included) and divides the frames
(summed over the seeds) by the wall time; the time spent in evaluations is also reported. With
``seeds`` > 1 the seeds train as one seed group (docs/design.md §11) and the figure is
``group_frames_per_s``; `training_benchmark` measures both, one after the other in one
process, so that they compare side by side. Full 1.75 M-frame runs are timed by the grid
(``wall_seconds`` in each run's metrics.csv).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from gvdn.experiments.config import build_config
from gvdn.experiments.methods import METHODS
from gvdn.experiments.training import GroupTrainer

DEFAULT_TRAIN_HOUSE = "house-I"
DEFAULT_TRAIN_FRAMES = 100_000


def training_frames_per_s(
    method: str, house: str, frames: int, data_dir: str | None = None, seeds: int = 1
) -> dict[str, Any]:
    """Train ``seeds`` seeds (0, 1, ...) of one method for ``frames`` frames each as one group
    (full-run defaults); return the frames summed over the seeds per second."""
    configs = [build_config(method=method, house=house, seed=s, data_dir=data_dir) for s in range(seeds)]
    trainer = GroupTrainer(configs)
    config = configs[0]
    evaluating = 0.0
    start = time.perf_counter()
    while trainer.frames < frames:
        trainer.train_step()
        if trainer.frames % config.eval_every == 0:
            t = time.perf_counter()
            trainer.record_evaluation()
            evaluating += time.perf_counter() - t
    elapsed = time.perf_counter() - start
    total = trainer.frames * seeds
    return {
        "frames_per_s": round(total / elapsed, 1),
        "train_only_frames_per_s": round(total / (elapsed - evaluating), 1),
        "evaluation_seconds": round(evaluating, 3),
        "frames": trainer.frames,
        "seconds": round(elapsed, 3),
    }


def training_benchmark(
    house: str = DEFAULT_TRAIN_HOUSE,
    frames: int = DEFAULT_TRAIN_FRAMES,
    methods: Sequence[str] | None = None,
    data_dir: str | None = None,
    progress: Callable[[str], None] | None = None,
    seeds: int = 1,
) -> dict[str, Any]:
    """``{"house", "frames", "train": [{"method", "frames_per_s", ...}]}`` for each method; with
    ``seeds`` > 1 each entry also has ``"seeds"`` and ``"group_frames_per_s"`` (the group
    measured right after the single seed) and their ``"ratio"``."""
    out = []
    for method in methods or METHODS:
        if progress is not None:
            progress(f"training {method} for {frames} frames")
        single = training_frames_per_s(method, house, frames, data_dir)
        entry: dict[str, Any] = {"method": method, **single}
        if seeds > 1:
            if progress is not None:
                progress(f"training {method} for {frames} frames × {seeds} seeds as one group")
            group = training_frames_per_s(method, house, frames, data_dir, seeds)
            entry.update(
                seeds=seeds,
                group_frames_per_s=group["frames_per_s"],
                group_train_only_frames_per_s=group["train_only_frames_per_s"],
                group_seconds=group["seconds"],
                ratio=round(group["frames_per_s"] / single["frames_per_s"], 2),
            )
        out.append(entry)
    return {"house": house, "frames": frames, "train": out}
