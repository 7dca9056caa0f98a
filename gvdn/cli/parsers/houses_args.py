"""``gvdn houses``' options; the command is `gvdn.cli.houses_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, add_houses


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "houses",
        help="print the houses' statistics",
        description="Viewpoints, floors, rooms (labels and viewpoints), objects, categories, "
        "targets with their target poses, mean optimal start distance and graph diameter, "
        "for house-I and house-II, any scan (--house SCAN) or all 90 scans (--all); and, but "
        "for --all, per perception mode what the robot sees and how the rule-based dialog does "
        "with it (the counts of `gvdn perception`).",
    )
    add_houses(p)
    p.add_argument(
        "--all",
        action="store_true",
        help="every one of the 90 Matterport3D scans (text: one line per scan)",
    )
    p.add_argument(
        "--viewpoints",
        action="store_true",
        help="list each viewpoint of the house(s): id, floor, room, neighbours and a pose to "
        "give `gvdn dialog --pose`",
    )
    p.add_argument(
        "--vocabulary",
        action="store_true",
        help="the dialog vocabulary of the house(s) (or --all): the labels kept as objects a "
        "person can place and those left out, with why (docs/dialog.md §11)",
    )
    add_data_dir(p)
    p.add_argument("--json", action="store_true", help='print {"houses": [...]} as JSON')
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="skip the sha256 check of the files against the manifest (for data edited on purpose)",
    )
    p.set_defaults(run="gvdn.cli.houses_cmd:run")
