"""Training throughput: frames per second of each method's training loop, on one core.

A measurement trains fresh runs for ``frames`` frames per seed exactly as `gvdn train` does
(the same defaults, evaluations every ``eval_every`` frames included) and divides the frames
(summed over the seeds) by the wall time; the time spent in evaluations is also reported. With
``seeds`` > 1 the seeds train as one seed group (docs/design.md §11) and the figure is
``group_frames_per_s``; `training_benchmark` measures both, one after the other in one
process, so that they compare side by side. Full 1.75 M-frame runs are timed by the grid
(``wall_seconds`` in each run's metrics.csv).

With ``limit``, each measurement is also set against the arithmetic its update schedule
implies (docs/benchmarks.md, "Training at the arithmetic limit"): every agent reports the FLOP
its update steps must compute (`gvdn.agents.base.Arithmetic`: forward passes and weight
gradients, e.g. 6·B·(D·H + H·A) per central DQN minibatch step), the core's float32 GEMM rate
is sampled at that update's shapes at every evaluation of the training run (outside its timed
part; the median is used), and the limit
is the frame rate at which those FLOP alone would take all the time:
``limit = frames / Σ_agents (FLOP_agent / GEMM rate_agent)``; ``share = frames/s / limit``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import torch

from gvdn.experiments.config import build_config
from gvdn.experiments.methods import METHODS
from gvdn.experiments.training import GroupTrainer

DEFAULT_TRAIN_HOUSE = "house-I"
DEFAULT_TRAIN_FRAMES = 100_000


GEMM_SECONDS = 0.3
"""length of a GEMM-rate measurement (our choice)"""
GEMM_SAMPLE_SECONDS = 0.05
"""length of each GEMM-rate sample taken during a training run (at every evaluation)"""


def gemm_rate(shape: tuple[int, int, int], seconds: float = GEMM_SECONDS) -> float:
    """FLOP/s of an update's dominant products on one thread (as training runs), float32: two
    forward products ``(rows, in) @ (in, hidden)`` (the online and target networks) and the
    weight gradient ``(in, rows) @ (rows, hidden)``, preallocated, repeated for ``seconds``."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _gemm_rate(shape, seconds)
    finally:
        torch.set_num_threads(threads)


def _gemm_rate(shape: tuple[int, int, int], seconds: float) -> float:
    rows, n_in, hidden = shape
    gen = torch.Generator().manual_seed(0)
    x, w = torch.rand(rows, n_in, generator=gen), torch.rand(n_in, hidden, generator=gen)
    d_hidden = torch.rand(rows, hidden, generator=gen)
    out, grad = torch.empty(rows, hidden), torch.empty(n_in, hidden)

    def once() -> None:
        torch.mm(x, w, out=out)
        torch.mm(x, w, out=out)
        torch.mm(x.t(), d_hidden, out=grad)

    for _ in range(3):
        once()
    calls, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        for _ in range(8):
            once()
        calls += 8
    return 6.0 * rows * n_in * hidden * calls / elapsed


def _arithmetic(trainer: GroupTrainer) -> list[dict[str, Any]]:
    """Each learning agent's update arithmetic so far (`Arithmetic`), as plain values."""
    out = []
    for role, agent in (("central", trainer.central), ("dialog", trainer.dialog_agent)):
        report = getattr(agent, "update_arithmetic", None)
        if report is not None:
            a = report()
            out.append({"agent": role, "flop": a.flop, "steps": a.steps, "shape": list(a.shape),
                        "formula": a.formula})  # fmt: skip
    return out


def _limit(entry: dict[str, Any], arithmetic: list[dict[str, Any]], rates: list[list[float]], frames: int) -> None:
    """Add the limit and the share (see the module docstring) to a measurement ``entry``."""
    seconds = 0.0
    for a, measured in zip(arithmetic, rates, strict=True):
        a["gemm_gflops"] = round(statistics.median(measured) / 1e9, 2)
        a["gemm_gflops_range"] = [round(min(measured) / 1e9, 2), round(max(measured) / 1e9, 2)]
        a["flop_per_frame"] = round(a["flop"] / frames, 1)
        a["steps_per_frame"] = round(a["steps"] / frames, 5)
        seconds += a["flop"] / (a["gemm_gflops"] * 1e9)
    entry["arithmetic"] = arithmetic
    entry["flop_per_frame"] = round(sum(a["flop"] for a in arithmetic) / frames, 1)
    entry["limit_frames_per_s"] = round(frames / seconds, 1) if seconds else None
    if seconds:
        entry["share"] = round(entry["frames_per_s"] / entry["limit_frames_per_s"], 3)
        entry["train_only_share"] = round(entry["train_only_frames_per_s"] / entry["limit_frames_per_s"], 3)


def training_frames_per_s(
    method: str, house: str, frames: int, data_dir: str | None = None, seeds: int = 1,
    limit: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """Train ``seeds`` seeds (0, 1, ...) of one method for ``frames`` frames each as one group
    (full-run defaults); return the frames summed over the seeds per second (and with
    ``limit``, that rate as a share of the limit of its update arithmetic)."""
    configs = [build_config(method=method, house=house, seed=s, data_dir=data_dir) for s in range(seeds)]
    trainer = GroupTrainer(configs)
    config = configs[0]
    rates: list[list[float]] = []
    evaluating = paused = 0.0
    start = time.perf_counter()
    while trainer.frames < frames:
        trainer.train_step()
        if trainer.frames % config.eval_every == 0:
            t = time.perf_counter()
            trainer.record_evaluation()
            evaluating += time.perf_counter() - t
            if limit:  # the GEMM rate, sampled through the run (not counted in its time)
                t = time.perf_counter()
                _sample_rates(trainer, rates)
                paused += time.perf_counter() - t
    elapsed = time.perf_counter() - start - paused
    total = trainer.frames * seeds
    entry = {
        "frames_per_s": round(total / elapsed, 1),
        "train_only_frames_per_s": round(total / (elapsed - evaluating), 1),
        "evaluation_seconds": round(evaluating, 3),
        "frames": trainer.frames,
        "seconds": round(elapsed, 3),
    }
    if limit:
        _sample_rates(trainer, rates)
        _limit(entry, _arithmetic(trainer), rates, total)
    return entry


def _sample_rates(trainer: GroupTrainer, rates: list[list[float]]) -> None:
    """One short GEMM-rate measurement per learning agent, at its update's shapes."""
    for i, a in enumerate(_arithmetic(trainer)):
        if i == len(rates):
            rates.append([])
        if min(a["shape"]) > 0:  # A2C knows its rollout's rows after its first update
            rates[i].append(gemm_rate(tuple(a["shape"]), GEMM_SAMPLE_SECONDS))


def training_benchmark(
    house: str = DEFAULT_TRAIN_HOUSE,
    frames: int = DEFAULT_TRAIN_FRAMES,
    methods: Sequence[str] | None = None,
    data_dir: str | None = None,
    progress: Callable[[str], None] | None = None,
    seeds: int = 1,
    limit: bool = False,
) -> dict[str, Any]:
    """``{"house", "frames", "train": [{"method", "frames_per_s", ...}]}`` for each method; with
    ``seeds`` > 1 each entry also has ``"seeds"`` and ``"group_frames_per_s"`` (the group
    measured right after the single seed) and their ``"ratio"``; with ``limit``, each entry
    has ``"limit_frames_per_s"``, ``"share"`` and the ``"arithmetic"`` behind them (and the
    group's as ``"group_limit_frames_per_s"``, ``"group_share"``, ``"group_arithmetic"``)."""
    out = []
    for method in methods or METHODS:
        if progress is not None:
            progress(f"training {method} for {frames} frames")
        single = training_frames_per_s(method, house, frames, data_dir, limit=limit)
        entry: dict[str, Any] = {"method": method, **single}
        if seeds > 1:
            if progress is not None:
                progress(f"training {method} for {frames} frames × {seeds} seeds as one group")
            group = training_frames_per_s(method, house, frames, data_dir, seeds, limit=limit)
            if limit:
                entry.update(group_limit_frames_per_s=group["limit_frames_per_s"],
                             group_share=group.get("share"), group_arithmetic=group["arithmetic"])  # fmt: skip
            entry.update(
                seeds=seeds,
                group_frames_per_s=group["frames_per_s"],
                group_train_only_frames_per_s=group["train_only_frames_per_s"],
                group_seconds=group["seconds"],
                ratio=round(group["frames_per_s"] / single["frames_per_s"], 2),
            )
        out.append(entry)
    result: dict[str, Any] = {"house": house, "frames": frames, "train": out}
    if limit:
        result["limit_formula"] = LIMIT_FORMULA
    return result


LIMIT_FORMULA = (
    "limit = frames / Σ_agents FLOP_agent / GEMM_agent, share = frames/s / limit; "
    "FLOP per central or dialog DQN minibatch step 6·B·(D·H + H·A) (online forward, target forward, "
    "weight gradients), per A2C update 4·N·(D·H + H·A) + 4·N·(D·H + H) + 2·n·(D·H + H) "
    "(actor and critic forward and weight gradients over the rollout's N rows, the critic's "
    "bootstrap on the last n observations); GEMM_agent: float32 rate of (B, D) @ (D, H) twice and "
    "(D, B) @ (B, H), sampled on this core through each run (median)"
)
