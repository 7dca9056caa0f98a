"""``gvdn demo``'s options; the command is `gvdn.cli.demo_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, add_perception, int_in
from gvdn.cli.common import seed as seed_arg
from gvdn.cli.parsers.defaults import DEMO_FRAMES, DEMO_METHOD


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "demo",
        help="one narrated episode of a trained agent, with a map picture",
        description="Load a run's checkpoint (--run) or, without one, first train a small "
        f"{DEMO_METHOD} run ({DEMO_FRAMES:,} frames, reused if present) into OUT; then play one greedy "
        "episode with action noise on, print every step (marking executed operator commands) and "
        "each dialog in natural language, and save a top-down map of the house with the path, "
        "the dialogs, the start and the target as OUT/demo_<house>_<target>_seed<S>.png "
        "(the narration beside it as .txt).",
    )
    p.add_argument("--run", dest="run_dir", metavar="DIR", help="a run directory (gvdn train / gvdn reproduce)")
    p.add_argument("--house", help="house to train on without --run (default house-I)")
    p.add_argument("--target", help="target category or index (default: drawn by --seed)")
    p.add_argument("--seed", type=seed_arg, help="seed of the start pose and the action noise (default: the first "
                   "of 0-19 whose episode succeeds with a dialog, as the paper's example does; said so)")  # fmt: skip
    p.add_argument("--out", metavar="DIR", help="where the picture goes (default runs/demo)")
    p.add_argument("--method", choices=["gvdn-d", "gvdn-a"], help=f"method to train without --run (default {DEMO_METHOD})")
    p.add_argument("--frames", type=int_in(1, 10**12), help=f"frames to train without --run (default {DEMO_FRAMES:,})")
    add_perception(p, "training without --run; a run keeps its own")
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.demo_cmd:run")
