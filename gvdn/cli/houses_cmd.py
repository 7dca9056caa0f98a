"""``gvdn houses``: the houses' statistics."""

from __future__ import annotations

import argparse
from typing import Any

from gvdn.cli.common import add_data_dir, add_houses, houses_of, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "houses",
        help="print the houses' statistics",
        description="Viewpoints, floors, rooms (labels and viewpoints), objects, categories, "
        "targets with their target poses, mean optimal start distance and graph diameter.",
    )
    add_houses(p)
    add_data_dir(p)
    p.add_argument("--json", action="store_true", help='print {"houses": [...]} as JSON')
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="skip the sha256 check of the files against the manifest (for data edited on purpose)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print the statistics."""
    from gvdn.world.loaders import load_house
    from gvdn.world.stats import house_summary

    summaries = [
        house_summary(load_house(h, args.data_dir, verify=not args.no_verify))
        for h in houses_of(args)
    ]
    if args.json:
        print_json({"houses": summaries})
    else:
        print("\n\n".join(_text(s) for s in summaries))
    return 0


def _text(s: dict[str, Any]) -> str:
    lines = [
        f"{s['name']} (scan {s['scan']})",
        f"  viewpoints {s['viewpoints']}, floors {s['floors']} "
        f"({' / '.join(map(str, s['viewpoints_per_floor']))} viewpoints)",
        f"  objects {s['objects']} ({s['objects_with_views']} with views), "
        f"categories {s['categories']}",
        f"  rooms {len(s['rooms'])}:",
    ]
    for r in s["rooms"]:
        lines.append(f"    {r['id']:>2}  {r['label'] or '(no label)':<22} {len(r['viewpoints'])} viewpoints")
    lines.append(f"  targets {len(s['targets'])}:")
    for t in s["targets"]:
        lines.append(
            f"    {t['category']:<18} {t['target_poses']} target poses, "
            f"{t['start_poses']} start poses, mean optimal distance {t['mean_optimal_distance']}"
        )
    lines.append(f"  mean optimal start distance {s['mean_optimal_distance']}, diameter {s['diameter']}")
    return "\n".join(lines)
