"""``gvdn bench``'s options; the command is `gvdn.cli.bench_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, int_in
from gvdn.envs.step_throughput import DEFAULT_HOUSE, DEFAULT_N_ENVS, DEFAULT_SECONDS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "bench",
        help="measure navigation throughput (steps per second)",
        description="Navigation throughput on one core: one env through gymnasium.make "
        "(random actions, resets included) and BatchedNavigation with 1, 64, 1024 and 65536 "
        "envs (pose transitions with noise, rewards, done flags and resets; and the same with "
        "the observation features gathered). The process pins itself to one CPU.",
    )
    p.add_argument(
        "--house",
        help=f"house name or scan id (default {DEFAULT_HOUSE}; house-I with --train)",
    )
    p.add_argument(
        "--seconds",
        type=_positive_float,
        default=DEFAULT_SECONDS,
        help=f"duration of each measurement in seconds (default {DEFAULT_SECONDS})",
    )
    p.add_argument(
        "--n-envs",
        type=int_in(1, 1024),
        nargs="+",
        default=list(DEFAULT_N_ENVS),
        metavar="N",
        help=f"batch sizes (default {' '.join(map(str, DEFAULT_N_ENVS))})",
    )
    p.add_argument(
        "--train",
        action="store_true",
        help="measure training frames/s per method instead (default house house-I)",
    )
    p.add_argument(
        "--frames",
        type=int_in(1, 10**12),
        default=100_000,
        help="with --train: frames trained per method (default 100000)",
    )
    p.add_argument(
        "--methods", nargs="+", metavar="M", help="with --train: methods (default all six)"
    )
    p.add_argument(
        "--seeds",
        type=int_in(1, 1000),
        default=1,
        help="with --train: also train this many seeds as one seed group right after each single "
        "seed, and report group_frames_per_s (frames summed over the seeds) and the ratio",
    )
    p.add_argument(
        "--limit",
        action="store_true",
        help="with --train: also time the core's float32 GEMM rate at each update's shapes (before "
        "and after each run) and report frames/s as a share of the limit the update arithmetic "
        "implies (the formula is printed)",
    )
    add_data_dir(p)
    p.add_argument(
        "--json",
        action="store_true",
        help='print {"house", "single_env_steps_per_s", "batched": [{"n_envs", "steps_per_s", '
        '"with_features_steps_per_s"}], "commit"} as JSON (with --train, the training figures '
        'and "commit")',
    )
    p.set_defaults(run="gvdn.cli.bench_cmd:run")


def _positive_float(text: str) -> float:
    """argparse type: a number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {value}")
    return value
