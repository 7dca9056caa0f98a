"""``gvdn episodes``'s options; the command is `gvdn.cli.episodes_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, int_in, seed
from gvdn.cli.parsers.defaults import DEFAULT_EPISODES, SPLIT_SEEDS

MAX_EPISODES = 1_000_000
"""the most episodes one file holds (the committed ones: 1000), checked before drawing"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "episodes",
        help="write a benchmark episode file (target, start pose, noise seed)",
        description="Draw N episodes of a house (its default targets; a target, then one of its "
        "start poses, as the training's evaluation set is drawn) with a noise seed each, and "
        "write them as JSON for `gvdn evaluate RUN --episodes FILE` and "
        "`gvdn.benchmark.evaluate`. The committed files (gvdn/benchmark/episodes/) are "
        f"--n {DEFAULT_EPISODES} with --seed {SPLIT_SEEDS['val']} (val) and {SPLIT_SEEDS['test']} (test).",
    )
    p.add_argument("--house", required=True, help="house-I, house-II, a scan id or procedural-<seed>")
    p.add_argument("--n", type=int_in(1, MAX_EPISODES), default=DEFAULT_EPISODES,
                   help=f"episodes (default {DEFAULT_EPISODES})")
    p.add_argument("--seed", type=seed, default=SPLIT_SEEDS["val"],
                   help=f"seed of the draws (default {SPLIT_SEEDS['val']}: the evaluation seed)")
    p.add_argument("--split", default=None, help="the split's name in the file (default: val for "
                   f"seed {SPLIT_SEEDS['val']}, test for {SPLIT_SEEDS['test']}, else custom)")
    p.add_argument("--out", required=True, metavar="FILE", help="where to write the JSON")
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.episodes_cmd:run")
