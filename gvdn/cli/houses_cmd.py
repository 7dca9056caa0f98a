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
        "targets with their target poses, mean optimal start distance and graph diameter; and "
        "per perception mode what the robot sees and how the rule-based dialog does with it "
        "(the counts of `gvdn perception`).",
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

    summaries = []
    for name in houses_of(args):
        house = load_house(name, args.data_dir, verify=not args.no_verify)
        summaries.append({**house_summary(house), "perception": _perception(house)})
    if args.json:
        print_json({"houses": summaries})
    else:
        print("\n\n".join(_text(s) for s in summaries))
    return 0


def _perception(house: Any) -> dict[str, Any]:
    """Per perception mode: what is seen and the rule-based dialog's figures."""
    from gvdn.dialog.rbd_stats import perception_summary
    from gvdn.world.perception import MODES

    return {mode: perception_summary(house, mode) for mode in MODES}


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
    lines.append("  perception:")
    for mode, p in s["perception"].items():
        lines.append(
            f"    {mode:<14} {p['named_objects_seen']} named objects seen, "
            f"{p['viewpoint_object_pairs']} (viewpoint, object) pairs "
            f"({p['pairs_in_another_room']} in another room), "
            f"{p['viewpoints_seeing_nothing']} viewpoints see nothing; rule-based dialog "
            f"{p['rbd_success_rate']:.1%} success, {p['rbd_wrong_room_rate']:.1%} wrong room"
        )
    return "\n".join(lines)
