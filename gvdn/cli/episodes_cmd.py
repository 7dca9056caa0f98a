"""``gvdn episodes``: write a benchmark episode file of a house (`gvdn.benchmark`).

Options: `gvdn.cli.parsers.episodes_args`.
"""

from __future__ import annotations

import argparse

from gvdn.benchmark import SPLIT_SEEDS, draw_episodes, write_episodes
from gvdn.envs.setup import resolve_house


def run(args: argparse.Namespace) -> int:
    """Draw and write."""
    house = resolve_house(args.house, args.data_dir)
    split = args.split or {v: k for k, v in SPLIT_SEEDS.items()}.get(args.seed, "custom")
    path = write_episodes(draw_episodes(house, args.n, args.seed, split), args.out)
    print(f"{path}: {args.n} episodes of {house.name} ({split}, seed {args.seed})")
    return 0
