"""How often a dialog can mislead, whatever order it informs the objects it sees in (issue 29).

Goal 2 of issue 29 asks for a GVDN variant whose dialogs mislead in at most 5 % of dialogs.
This script measures what the robot's own information allows: from every probe viewpoint of a
house set (`gvdn.dialog.ceiling.probe_viewpoints`), a dialog that informs the seen objects of
the dialog vocabulary one per turn in a fixed order, against the noiseless simulated operator
(docs/dialog.md §2: the candidate rooms shrink with every inform; one left → it settles there).
Orders: largest box first (the RBD script's), nearest first, and only objects within a depth
radius (the robot has depth; anything farther is not said). A dialog ends ``success`` (settled
on the robot's room), ``misled`` (settled on another), ``no room fits`` or ``unresolved``. The
ceiling (`gvdn.dialog.ceiling.best_informs`, which knows the room) misleads never.

    python benchmarks/dialog_order_bound.py r2r-val-unseen [--json OUT]

Measured on r2r-val-unseen (952 probe viewpoints; docs/experiments.md): largest first 69.3 %
success / 13.4 % misled; nearest first 67.4 / 14.0; only objects within 2 m 56.9 / 6.9, 3 m
67.3 / 10.2, 4 m 68.5 / 12.1. No order of what the robot sees reaches 5 % misled at a useful
success rate: the misleading informs name objects that the operator's map places in another
room (an object's room is the room of the viewpoint it looks largest from), near ones too.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from gvdn.dialog.ceiling import probe_viewpoints
from gvdn.dialog.operator import room_masks
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import House
from gvdn.world.house_sets import expand_houses
from gvdn.world.loaders import load_house
from gvdn.world.perception import sightings

OUTCOMES = ("success", "misled", "no room fits", "unresolved")
Order = Callable[[dict[str, int], dict[str, float]], list[str]]
"""(largest box area, nearest distance) per seen category → the categories to inform, in order"""


def _within(metres: float) -> Order:
    return lambda area, dist: sorted((c for c in area if dist[c] <= metres), key=lambda c: (-area[c], c))


ORDERS: dict[str, Order] = {
    "largest first (the RBD script)": lambda area, dist: sorted(area, key=lambda c: (-area[c], c)),
    "nearest first": lambda area, dist: sorted(area, key=lambda c: (dist[c], c)),
    "within 2 m, largest first": _within(2.0),
    "within 3 m, largest first": _within(3.0),
    "within 4 m, largest first": _within(4.0),
}


def seen_at(house: House) -> list[tuple[dict[str, int], dict[str, float]]]:
    """Per viewpoint: each seen category's largest box (px²) and nearest distance (m), over the
    dialog vocabulary, under the default perception (line-of-sight)."""
    vocabulary = set(dialog_vocabulary(house))
    s = sightings(house)
    out: list[tuple[dict[str, int], dict[str, float]]] = [({}, {}) for _ in range(house.n_viewpoints)]
    for v, o, a, d in zip(s.viewpoint.tolist(), s.object_id.tolist(), s.area.tolist(), s.distance_m.tolist(),
                          strict=True):  # fmt: skip
        c = str(house.objects[o].category)
        if c in vocabulary:
            area, dist = out[v]
            area[c] = max(area.get(c, -1), a)
            dist[c] = min(dist.get(c, float("inf")), d)
    return out


def outcome(informs: list[str], masks: dict[str, int], room: int, n_rooms: int) -> str:
    """The noiseless operator's verdict on a dialog that informs ``informs`` in turn."""
    candidates = (1 << n_rooms) - 1
    for c in informs:
        candidates &= masks.get(c, 0)
        if candidates == 0:
            return "no room fits"
        if candidates & (candidates - 1) == 0:  # one room left: the operator settles there
            return "success" if candidates == 1 << room else "misled"
    return "unresolved"


def measure(houses: str) -> dict[str, dict[str, float]]:
    """Each order's share of probe viewpoints per outcome, over the houses of ``houses``."""
    counts = {name: Counter[str]() for name in ORDERS}
    for scan in expand_houses(houses):
        house = load_house(scan)
        masks = room_masks(house)
        seen = seen_at(house)
        for v in probe_viewpoints(house):
            area, dist = seen[v]
            for name, order in ORDERS.items():
                counts[name][outcome(order(area, dist), masks, house.viewpoints[v].region, len(house.rooms))] += 1
    return {name: {"viewpoints": sum(c.values()), **{k: c[k] / max(1, sum(c.values())) for k in OUTCOMES}}
            for name, c in counts.items()}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("houses", help="a house set or houses joined by commas (e.g. r2r-val-unseen)")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON here")
    args = parser.parse_args()
    figures = measure(args.houses)
    for name, f in figures.items():
        print(f"{name:32s} {int(f['viewpoints']):5d} viewpoints  "
              + "  ".join(f"{k} {100 * f[k]:5.1f} %" for k in OUTCOMES))  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps({"houses": args.houses, "orders": figures}, indent=2) + "\n")


if __name__ == "__main__":
    main()
