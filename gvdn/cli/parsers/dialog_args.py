"""``gvdn dialog``'s options; the command is `gvdn.cli.dialog_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import (
    add_data_dir,
    add_perception,
    add_config_setters,
    int_in,
    positive_int,
    seed,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "dialog",
        help="play one dialog with the simulated operator (rule-based or typed by you)",
        description="Play one dialog between the robot and the simulated remote operator and "
        "print it in natural language. Without --interactive the robot follows the rule-based "
        "dialog script; with it you choose the robot's dialog acts yourself.",
    )
    p.add_argument(
        "--house",
        default="house-I",
        help="house-I, house-II, a scan id or procedural-<seed> (default: house-I)",
    )
    p.add_argument(
        "--pose",
        metavar="VIEWPOINT,H,E",
        help="robot pose: viewpoint id (or a unique prefix), heading 0..11, elevation 0..2 "
        "(default: drawn at random; `gvdn houses --house H --viewpoints` lists the viewpoints)",
    )
    p.add_argument("--target", metavar="CATEGORY",
                   help="target object category, e.g. fireplace (default: one of the house's targets, drawn)")
    p.add_argument(
        "--interactive", action="store_true", help="type the robot's dialog acts yourself"
    )
    p.add_argument(
        "--seed", type=seed, default=None,
        help="seed of the drawn start and target (without --pose / --target); with --train the run "
        "seed (default 0)",
    )
    train = p.add_argument_group("training the dialog agent alone (--train)")
    train.add_argument("--train", action="store_true",
                       help="train the dialog DQN on gvdn/Dialog-v0, then probe every viewpoint")
    train.add_argument("--turns", type=int_in(1, 10**12), default=100_000,
                       help="dialog turns to train (default 100000)")
    train.add_argument("--config", metavar="FILE",
                       help="a TOML config: its [dialog_dqn], [operator], [dialog_rewards], [task]")
    train.add_argument("--probe-every", type=positive_int, metavar="TURNS",
                       help="also probe every this many turns (a 'probes' list)")
    add_config_setters(train)
    train.add_argument("--json", action="store_true", help="print the result as JSON")
    add_perception(p, "what the robot lists and informs")
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.dialog_cmd:run")
