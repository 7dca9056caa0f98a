"""``gvdn bench``: simulator throughput, printed as a table or as JSON.

Each measurement is one function returning a JSON-ready dict section (`_navigation` today);
`run` pins the process to one core, collects the sections and prints them. A further
measurement (e.g. training throughput behind ``--train``) is one more option, one more section
function and one more table printer. Options: `gvdn.cli.parsers.bench_args`.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from gvdn.cli.common import print_json
from gvdn.envs.step_throughput import DEFAULT_HOUSE, navigation_benchmark, pin_to_one_core
from gvdn.errors import ConfigError
from gvdn.experiments.methods import METHODS
from gvdn.experiments.train_throughput import DEFAULT_TRAIN_HOUSE, training_benchmark
from gvdn.provenance import with_commit


def run(args: argparse.Namespace) -> int:
    """Measure and print."""
    pin_to_one_core()
    if args.train:
        result = _training(args)
        print_json(with_commit(result)) if args.json else print(training_table(result))
        return 0
    result = _navigation(args)
    if args.json:
        print_json(with_commit(result))
    else:
        print(navigation_table(result))
    return 0


def _training(args: argparse.Namespace) -> dict[str, Any]:
    """The training section: frames/s of each method's training loop."""
    unknown = [m for m in args.methods or () if m not in METHODS]
    if unknown:
        raise ConfigError(f"unknown method {unknown[0]!r}: use {', '.join(METHODS)}")
    return training_benchmark(
        args.house or DEFAULT_TRAIN_HOUSE, args.frames, args.methods, args.data_dir, _progress,
        seeds=args.seeds, limit=args.limit,
    )


def training_table(result: dict[str, Any]) -> str:
    """Training throughput per method as a text table (with the limit and share if measured)."""
    rows = result["train"]
    group = any("seeds" in row for row in rows)
    limit = "limit_formula" in result
    head = f"{'method':<12}  {'frames/s':>10}  {'without evaluations':>20}"
    if limit:
        head += f"  {'limit':>10}  {'share':>6}"
    if group:
        seeds = rows[0]["seeds"]
        head += f"  {f'{seeds} seeds, frames/s':>20}  {'ratio':>6}" + (f"  {'share':>6}" if limit else "")
    lines = [f"training throughput on {result['house']}, one core, first {result['frames']} frames", head]
    for row in rows:
        line = (f"{row['method']:<12}  {row['frames_per_s']:>10,.0f}"
                f"  {row['train_only_frames_per_s']:>20,.0f}")  # fmt: skip
        if limit:
            line += f"  {_number(row.get('limit_frames_per_s'))}  {_share(row.get('share'))}"
        if group:
            line += f"  {row['group_frames_per_s']:>20,.0f}  {row['ratio']:>6.2f}"
            if limit:
                line += f"  {_share(row.get('group_share'))}"
        lines.append(line)
    if limit:
        lines += ["", result["limit_formula"]]
        for row in rows:
            for a in row["arithmetic"]:
                lines.append(f"  {row['method']} {a['agent']}: {a['formula']} × {a['steps_per_frame']:.4g} "
                             f"per frame = {a['flop_per_frame'] / 1e3:,.0f} kFLOP/frame at "
                             f"{a['gemm_gflops']:.1f} GFLOP/s")  # fmt: skip
    return "\n".join(lines)


def _number(value: float | None) -> str:
    return f"{'-':>10}" if value is None else f"{value:>10,.0f}"


def _share(value: float | None) -> str:
    return f"{'-':>6}" if value is None else f"{value:>6.2f}"


def _navigation(args: argparse.Namespace) -> dict[str, Any]:
    """The navigation section (the whole ``--json`` document without ``--train``)."""
    return navigation_benchmark(
        args.house or DEFAULT_HOUSE, args.seconds, args.n_envs, args.data_dir, progress=_progress
    )


def _progress(message: str) -> None:
    print(f"gvdn bench: measuring {message} ...", file=sys.stderr, flush=True)


def navigation_table(result: dict[str, Any]) -> str:
    """The navigation figures as an aligned text table (steps per second)."""
    rows = [("gymnasium.make, 1 env", result["single_env_steps_per_s"], None)]
    rows += [
        (f"BatchedNavigation, {b['n_envs']} envs", b["steps_per_s"], b["with_features_steps_per_s"])
        for b in result["batched"]
    ]
    width = max(len(r[0]) for r in rows)
    lines = [
        f"navigation throughput on {result['house']}, one core (steps per second)",
        f"{'':<{width}}  {'steps/s':>14}  {'with features':>14}",
    ]
    for label, plain, features in rows:
        with_features = "-" if features is None else f"{features:,.0f}"
        lines.append(f"{label:<{width}}  {plain:>14,.0f}  {with_features:>14}")
    return "\n".join(lines)
