"""``gvdn perception``'s options; the command is `gvdn.cli.perception_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, add_perception


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "perception",
        help="what the robot sees in a house, per perception mode",
        description="Without --json: a table of both perception modes side by side (named "
        "objects seen, (viewpoint, object) pairs, pairs in another room than the viewpoint, "
        "viewpoints that see nothing, rule-based dialog success and wrong-room rate). With "
        "--json: every sighting (viewpoint, view 0..35, object, category, box [x, y, w, h] in "
        "the 640x480 image, distance in metres, source annotated or line-of-sight) under "
        "--perception.",
    )
    p.add_argument(
        "--house", required=True, help="house-I, house-II, a scan id or procedural-<seed>"
    )
    add_perception(p, "with --json")
    p.add_argument("--json", action="store_true", help="print every sighting as JSON")
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.perception_cmd:run")
