"""``gvdn reproduce``'s options; the command is `gvdn.cli.reproduce_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, add_perception, int_in, seed_list
from gvdn.errors import ConfigError
from gvdn.experiments.config import MAX_EVAL_EPISODES, MAX_FRAMES, PAPER_FRAMES
from gvdn.experiments.grid.spec import BACKENDS, QUICK_EVAL_EPISODES, QUICK_EVAL_EVERY, QUICK_FRAMES
from gvdn.experiments.methods import METHODS, method_spec


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper's experiment grid, then plot and write RESULTS.md",
        description="Train every method × house × seed of the paper's grid (6 methods × house-I, "
        f"house-II × seeds 0 1 2 × {PAPER_FRAMES:,} frames) into OUT/<method>__<house>__<seed>/, "
        "the seeds of a method and house as one seed group in one process, "
        "skipping complete runs and resuming interrupted ones, then draw the figures into "
        "OUT/figures/ and write OUT/RESULTS.md. The command line and wall time go to "
        "OUT/reproduce.json. Exit status 1 if a run failed (the others still run).",
    )
    p.add_argument("--out", metavar="DIR",
                   help="grid directory (default runs/reproduce, or runs/reproduce-quick with --quick)")  # fmt: skip
    p.add_argument("--experiment", metavar="NAME|FILE",
                   help="another experiment than the paper's grid: cross-house (configs/cross-house.toml: "
                   "train on train-split scans, test on val-split scans) or a TOML file of that form")  # fmt: skip
    p.add_argument("--quick", action="store_true",
                   help=f"a first look in a few minutes: seeds 0 1, {QUICK_FRAMES:,} frames, evaluation "
                   f"every {QUICK_EVAL_EVERY:,} frames on {QUICK_EVAL_EPISODES} episodes")  # fmt: skip
    p.add_argument("--methods", nargs="+", type=_method, metavar="METHOD",
                   help=f"methods (default all: {' '.join(METHODS)}; ours: e.g. gvdn-a+memory)")  # fmt: skip
    p.add_argument("--houses", nargs="+", metavar="HOUSE",
                   help="houses: house-I, house-II, a scan id or procedural-<seed>[-FxRxV] (default house-I house-II)")  # fmt: skip
    p.add_argument("--seeds", type=seed_list, metavar="SEEDS",
                   help="N (seeds 0..N-1), A-B or A,B,C (default 3; --quick 2); the seeds of each "
                   "method and house train together as one seed group")  # fmt: skip
    p.add_argument("--frames", type=int_in(1, MAX_FRAMES), help="frames per run (overrides --quick's too)")
    p.add_argument("--eval-every", type=int_in(1, MAX_FRAMES), help="frames between evaluations (default 5000)")
    p.add_argument("--eval-episodes", type=int_in(1, MAX_EVAL_EPISODES), help="episodes per evaluation (default 100; --quick 50)")
    p.add_argument("--config", metavar="FILE", help="a TOML config applied to every run before the grid's settings")
    add_perception(p, "every run's features and dialogs; default: the config's, line-of-sight")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: a process pool on this machine (default); ray: one Ray task per run")  # fmt: skip
    p.add_argument("--address", metavar="ADDR",
                   help="Ray cluster address (e.g. auto or ray://host:10001); default: a local Ray instance")  # fmt: skip
    p.add_argument("--workers", type=int_in(1, 1024),
                   help="parallel runs (local) or CPUs of the local Ray instance (default: the cores)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar (per-run lines still print)")
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.reproduce_cmd:run")


def _method(text: str) -> str:
    """``--methods``: one of the paper's six, or one with our extensions (``gvdn-a+memory``)."""
    try:
        method_spec(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text
