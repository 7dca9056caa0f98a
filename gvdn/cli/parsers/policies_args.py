"""``gvdn policies``' options; the command is `gvdn.cli.policies_cmd`."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "policies",
        help="list the published policies and their names",
        description="List every policy.pt committed under docs/results (read from the files "
        "each time): its name, method, condition, the houses it trained on, seed, frames, its "
        "published success rate (on the unseen houses, from unseen.json, else its last "
        "evaluation, the last metrics.csv row) and its size. `gvdn evaluate NAME`, "
        "`gvdn operator --robot NAME` and gvdn.load_policy(NAME) take a name from this list "
        "(docs/benchmark.md, 'Published policies by name').",
    )
    p.add_argument("filter", metavar="TEXT", nargs="?", help="only the names that contain TEXT")
    p.add_argument("--json", action="store_true", help='print {"policies": [...]} as JSON')
    p.set_defaults(run="gvdn.cli.policies_cmd:run")
