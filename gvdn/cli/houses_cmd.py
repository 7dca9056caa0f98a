"""``gvdn houses``: the houses' statistics. Options: `gvdn.cli.parsers.houses_args`."""

from __future__ import annotations

import argparse
from typing import Any

from gvdn.cli.common import houses_of, print_json
from gvdn.dialog.rbd_stats import perception_summary
from gvdn.dialog.vocabulary import excluded_because, house_vocabulary
from gvdn.errors import ConfigError
from gvdn.world.house_stats import house_summary
from gvdn.world.loaders import load_houses
from gvdn.world.perception import MODES


def run(args: argparse.Namespace) -> int:
    """Print the statistics."""
    if args.all and args.houses:
        raise ConfigError("give either --all or --house, not both")
    if args.all and args.viewpoints:
        raise ConfigError("--viewpoints lists the viewpoints of --house H (or the two paper houses), not of --all")
    names = None if args.all else houses_of(args)
    houses = load_houses(names, args.data_dir, verify=not args.no_verify)
    if args.vocabulary or args.viewpoints:
        listed, text = (vocabulary_list, _vocabulary_text) if args.vocabulary else (viewpoint_list, _viewpoints_text)
        listing = [listed(h) for h in houses]
        if args.json:
            print_json({"houses": listing})
        else:
            print(text(listing))
        return 0
    summaries = [house_summary(h) for h in houses]
    if not args.all:  # a few seconds per house and mode: `gvdn perception --house` for others
        summaries = [{**s, "perception": _perception(h)} for s, h in zip(summaries, houses, strict=True)]
    if args.json:
        print_json({"houses": summaries})
    elif args.all:
        print(_table(summaries))
    else:
        print("\n\n".join(_text(s) for s in summaries))
    return 0


def vocabulary_list(house: Any) -> dict[str, Any]:
    """A house's dialog vocabulary (the objects rule) and the labels it leaves out, with why."""
    return {"house": house.name, "scan": house.scan, "labels": len(house.vocabulary),
            "vocabulary": list(house_vocabulary(house)),
            "left_out": {c: why for c in house.vocabulary if (why := excluded_because(c))}}  # fmt: skip


def _vocabulary_text(listing: list[dict[str, Any]]) -> str:
    """One line per house, then the distinct labels left out of all of them."""
    lines = []
    for x in listing:
        out = ", ".join(f"{c!r} ({why})" for c, why in x["left_out"].items()) or "nothing"
        lines.append(f"{x['house']}: {len(x['vocabulary'])} of {x['labels']} labels said; left out: {out}")
    labels = {c for x in listing for c in (*x["vocabulary"], *x["left_out"])}
    dropped = {c for x in listing for c in x["left_out"]}
    lines.append(f"{len(listing)} houses: {len(dropped)} of {len(labels)} distinct labels left out")
    return "\n".join(lines)


def viewpoint_list(house: Any) -> dict[str, Any]:
    """A house's viewpoints in its fixed order: id, floor (numbered from 1, as everywhere a
    person reads it), room name, neighbours, and a pose string for ``gvdn dialog --pose``."""
    return {
        "house": house.name,
        "viewpoints": [
            {"index": i, "id": vp.id, "floor": vp.floor + 1, "room": house.rooms[vp.region].name,
             "neighbors": len(vp.neighbors), "pose": f"{vp.id},0,1"}
            for i, vp in enumerate(house.viewpoints)
        ],
    }  # fmt: skip


def _house_viewpoints_text(listing: dict[str, Any]) -> str:
    rows = listing["viewpoints"]
    lines = [f"{listing['house']}: {len(rows)} viewpoints (a pose is VIEWPOINT,HEADING 0..11,ELEVATION 0..2; "
             "a unique prefix of the id will do)",
             f"  {'#':>3}  {'viewpoint id':<32}  {'floor':>5}  {'room':<22}  {'nbrs':>4}  example --pose"]  # fmt: skip
    for r in rows:
        lines.append(f"  {r['index']:>3}  {r['id']:<32}  {r['floor']:>5}  {r['room']:<22}  {r['neighbors']:>4}  {r['pose']}")
    return "\n".join(lines)


def _viewpoints_text(listing: list[dict[str, Any]]) -> str:
    return "\n\n".join(_house_viewpoints_text(x) for x in listing)


def _table(summaries: list[dict[str, Any]]) -> str:
    """One line per house: the figures of `_text` that fit on a line."""
    header = (
        f"{'scan':<11} {'name':<8} {'split':<5} {'vps':>4} {'fl':>2} {'rooms':>5} "
        f"{'unnamed':>7} {'objects':>7} {'seen':>4} {'cats':>4} {'tgts':>4} {'dist':>5} {'diam':>4}"
    )
    lines = [header]
    for s in summaries:
        name = s["name"] if s["name"] != s["scan"] else ""
        dist = "-" if s["mean_optimal_distance"] is None else f"{s['mean_optimal_distance']:.2f}"
        lines.append(
            f"{s['scan']:<11} {name:<8} {s['split'] or '-':<5} {s['viewpoints']:>4} "
            f"{s['floors']:>2} {len(s['rooms']):>5} {s['unnamed_rooms']:>7} {s['objects']:>7} "
            f"{s['objects_with_views']:>4} {s['categories']:>4} {len(s['targets']):>4} "
            f"{dist:>5} {s['diameter']:>4}"
        )
    counts = [len(s["targets"]) for s in summaries]
    spread = ", ".join(f"{counts.count(n)} with {n}" for n in sorted(set(counts), reverse=True))
    lines.append(f"{len(summaries)} houses; targets: {spread}")
    return "\n".join(lines)


def _perception(house: Any) -> dict[str, Any]:
    """Per perception mode: what is seen and the rule-based dialog's figures."""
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
        lines.append(f"    {r['id']:>2}  {r['name']:<22} {len(r['viewpoints'])} viewpoints")
    why = f" {s['no_targets']}" if "no_targets" in s else ""
    lines.append(f"  targets {len(s['targets'])}:{why}")
    for t in s["targets"]:
        lines.append(
            f"    {t['category']:<18} {t['target_poses']} target poses, "
            f"{t['start_poses']} start poses, mean optimal distance {t['mean_optimal_distance']}"
        )
    lines.append(f"  mean optimal start distance {s['mean_optimal_distance']}, diameter {s['diameter']}")
    if s.get("split"):
        lines[0] += f", {s['split']} split"
    if "perception" in s:
        lines.append("  perception:")
    for mode, p in s.get("perception", {}).items():
        lines.append(
            f"    {mode:<14} {p['named_objects_seen']} named objects seen, "
            f"{p['viewpoint_object_pairs']} (viewpoint, object) pairs "
            f"({p['pairs_in_another_room']} in another room), "
            f"{p['viewpoints_seeing_nothing']} viewpoints see nothing; rule-based dialog "
            f"{p['rbd_success_rate']:.1%} success, {p['rbd_wrong_room_rate']:.1%} wrong room"
            + _probe_text(p.get("ceiling"))
        )
    return "\n".join(lines)


def _probe_text(probe: dict[str, int] | None) -> str:
    """The dialog probe of every viewpoint: the script against the best dialog possible."""
    if not probe:
        return ""
    return (f"; probe of {probe['viewpoints']} viewpoints: script {probe['script_success']} "
            f"succeed / {probe['script_misled']} mislead, best possible {probe['success']}")  # fmt: skip
