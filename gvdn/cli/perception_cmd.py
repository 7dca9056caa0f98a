"""``gvdn perception``: what the robot sees in a house, under each perception mode (docs/design.md §4a).

* ``gvdn perception --house H`` prints both modes side by side: named objects seen,
  (viewpoint, object) pairs, pairs whose object lies in another room than the viewpoint,
  viewpoints that see nothing, and the rule-based dialog's success rate and how often it
  names a wrong room (over every pose × default target);
* ``gvdn perception --house H [--perception P] --json`` prints every sighting of every pose:
  ``{"house", "scan", "perception", "range_m", "sightings": [{"viewpoint", "view", "object",
  "category", "box", "distance_m", "source"}, ...], "ceiling": {...}}`` (``range_m`` is null
  for ``annotated``, which has no range; ``distance_m`` is rounded to the millimetre).
  ``"ceiling"`` counts the probe viewpoints (every viewpoint with neighbours, heading 0, level,
  the house's first target): ``{"viewpoints", "success", "script_success", "script_misled"}``,
  where the best dialog possible succeeds and where the RBD script succeeds and misleads
  (`gvdn.dialog.ceiling`, docs/dialog.md §10).

Options: `gvdn.cli.parsers.perception_args`.
"""

from __future__ import annotations

import argparse
from typing import Any

from gvdn.cli.common import print_json
from gvdn.dialog.ceiling import ceiling_summary
from gvdn.dialog.rbd_stats import perception_summary
from gvdn.envs.setup import resolve_house
from gvdn.world.perception import MODES, make_perception, sightings
from gvdn.world.task import choose_targets


def run(args: argparse.Namespace) -> int:
    """Print the table or the sightings."""
    perception = make_perception(args.perception)
    house = resolve_house(args.house, args.data_dir)
    if args.json:
        print_json(sightings_document(house, perception))
    else:
        print(comparison_table(house))
    return 0


def sightings_document(house: Any, perception: Any) -> dict[str, Any]:
    """The ``--json`` document."""
    seen = sightings(house, perception)
    return {
        "house": house.name,
        "scan": house.scan,
        "perception": perception.mode,
        "range_m": perception.range_m if perception.mode == "line-of-sight" else None,
        "sightings": seen.records(),
        "ceiling": ceiling_summary(house, choose_targets(house)[0], perception),
    }


ROWS = (
    ("named objects seen", "named_objects_seen", "{}"),
    ("(viewpoint, object) pairs", "viewpoint_object_pairs", "{}"),
    ("pairs whose object is in another room", "pairs_in_another_room", "{}"),
    ("viewpoints that see nothing", "viewpoints_seeing_nothing", "{}"),
    ("rule-based dialog: success", "rbd_success_rate", "{:.1%}"),
    ("rule-based dialog: names a wrong room", "rbd_wrong_room_rate", "{:.1%}"),
)


def comparison_table(house: Any) -> str:
    """Both modes side by side."""
    columns = {mode: perception_summary(house, mode) for mode in MODES}
    named = next(iter(columns.values()))["named_objects"]
    width = max(len(label) for label, _, _ in ROWS) + 2
    lines = [
        f"{house.name} (scan {house.scan}): {house.n_viewpoints} viewpoints, {named} named "
        f"objects; rule-based dialog over every pose x default target",
        " " * width + "".join(f"{mode:>15}" for mode in MODES),
    ]
    for label, key, fmt in ROWS:
        cells = "".join(f"{fmt.format(columns[m][key]):>15}" for m in MODES)
        lines.append(f"{label:<{width}}{cells}")
    for label, key in PROBE_ROWS:
        cells = "".join(f"{_probe(columns[m]['ceiling'], key):>15}" for m in MODES)
        lines.append(f"{label:<{width}}{cells}")
    return "\n".join(lines)


PROBE_ROWS = (
    ("probe: script succeeds", "script_success"),
    ("probe: script misleads", "script_misled"),
    ("probe: best dialog possible succeeds", "success"),
)
"""the dialog probe of every viewpoint with neighbours (docs/dialog.md §10)"""


def _probe(counts: dict[str, int] | None, key: str) -> str:
    return "—" if counts is None else f"{counts[key]} of {counts['viewpoints']}"
