"""``gvdn train``'s options; the command is `gvdn.cli.train_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, add_perception, add_config_setters, int_in, seed_list
from gvdn.experiments.config import MAX_EVAL_EPISODES, MAX_FRAMES, MAX_N_ENVS, ExperimentConfig
from gvdn.experiments.methods import METHODS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    defaults = ExperimentConfig()  # what the help prints
    p = sub.add_parser(
        "train",
        help="train one method (resumes an interrupted run)",
        description="Train one method on one house with one seed (--seed) or with many seeds at "
        "once in one process (--seeds: a seed group, every seed's robots stepped and networks "
        "computed as one batch, each seed with its own random streams and its own run directory "
        "OUT/<method>__<house>__<seed>). Every --eval-every frames the greedy policy is "
        f"evaluated on {defaults.eval_episodes} fixed episodes (noise on), a row is appended to "
        "metrics.csv and a checkpoint written; re-running the same command resumes ('resuming run X "
        "from N frames'), and re-running it with a larger --frames continues a finished run to the "
        "new budget, its rows kept (docs/agents.md, 'A larger budget').",
    )
    p.add_argument("--method", metavar="METHOD", help=f"{', '.join(sorted(METHODS))}, or one with our "
                   f"extensions, e.g. gvdn-a+memory (default {defaults.method})")  # fmt: skip
    p.add_argument(
        "--house", help=f"house-I, house-II, a scan id or procedural-<seed> (default {defaults.house})"
    )
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, help=f"random seed (default {defaults.seed})")
    seeds.add_argument("--seeds", type=seed_list, metavar="SEEDS",
                       help="a seed group: N (seeds 0..N-1), A-B or A,B,C; needs --out")  # fmt: skip
    p.add_argument("--frames", type=int_in(1, MAX_FRAMES), help=f"navigation frames (default {defaults.frames})")
    p.add_argument(
        "--eval-every",
        type=int_in(1, MAX_FRAMES),
        help=f"frames between evaluations (default {defaults.eval_every})",
    )
    p.add_argument(
        "--eval-episodes",
        type=int_in(1, MAX_EVAL_EPISODES),
        help=f"episodes per evaluation (default {defaults.eval_episodes})",
    )
    p.add_argument(
        "--n-envs", type=int_in(1, MAX_N_ENVS), help=f"robots per seed stepped together (default {defaults.n_envs})"
    )
    add_perception(p, "features and dialogs; default: the config's, line-of-sight")
    p.add_argument("--config", metavar="FILE", help="a TOML config; flags override it")
    add_config_setters(p)
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/METHOD__HOUSE__SEED); "
                   "with --seeds the directory that holds one run directory per seed")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.train_cmd:run")
