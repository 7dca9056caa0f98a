"""The derived fields of a house, exactly as the data README §5 defines them.

* floors: 1-D k-means on viewpoint floor heights, k = the Matterport level count;
* a viewpoint without an official region takes the region of its nearest unobstructed
  neighbour on the same floor;
* an object's region: ``largest_view`` → ``nearest_listed_viewpoint`` → ``nearest_viewpoint``;
* an object's floor: the highest floor whose height − 0.25 m lies below its centre.
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Mapping, Sequence

from gvdn.world.house import ObjectViews, Position, Viewpoint

OBJECT_FLOOR_MARGIN_M = 0.25
FLOOR_GAP_M = 1.5
"""our choice: without a level count, floors are split where sorted heights jump by > 1.5 m"""


def kmeans_1d(values: Sequence[float], k: int, iterations: int = 100) -> list[int]:
    """Cluster scalars into k groups (Lloyd's algorithm, quantile start); labels bottom-up."""
    order = sorted(values)
    centres = [order[min(len(order) - 1, int((i + 0.5) * len(order) / k))] for i in range(k)]
    labels = [0] * len(values)
    for _ in range(iterations):
        new = [min(range(k), key=lambda c: (abs(v - centres[c]), c)) for v in values]
        groups = [[v for v, lab in zip(values, new, strict=True) if lab == c] for c in range(k)]
        centres = [sum(g) / len(g) if g else centres[c] for c, g in enumerate(groups)]
        if new == labels:
            break
        labels = new
    rank = {c: r for r, c in enumerate(sorted(range(k), key=lambda c: centres[c]))}
    return [rank[lab] for lab in labels]


def floors(
    floor_z: Mapping[str, float], ids: Sequence[str], n_levels: int | None
) -> tuple[dict[str, int], tuple[float, ...]]:
    """Assign each viewpoint a floor; return (viewpoint → floor, median height of each floor)."""
    values = [floor_z[vp] for vp in ids]
    if n_levels is None:
        order = sorted(values)
        n_levels = 1 + sum(b - a > FLOOR_GAP_M for a, b in itertools.pairwise(order))
    k = max(1, min(n_levels, len(set(values))))
    labels = kmeans_1d(values, k)
    floor_of = dict(zip(ids, labels, strict=True))
    heights = tuple(
        round(statistics.median(v for v, lab in zip(values, labels, strict=True) if lab == f), 4)
        for f in range(k)
    )
    return floor_of, heights


def viewpoint_regions(
    ids: Sequence[str],
    official: Mapping[str, int],
    neighbors: Mapping[str, Sequence[str]],
    positions: Mapping[str, Position],
    floor_of: Mapping[str, int],
    source: str,
) -> tuple[dict[str, int], dict[str, str]]:
    """Region of every viewpoint; one without an official region gets its nearest neighbour's.

    The neighbour is the nearest unobstructed one on the same floor that has an official
    region; failing that, the nearest viewpoint on the same floor that has one.
    """
    region = {vp: official[vp] for vp in ids if vp in official}
    how = {vp: source for vp in region}
    for vp in ids:
        if vp in region:
            continue
        same_floor = [n for n in neighbors[vp] if floor_of[n] == floor_of[vp] and n in official]
        if not same_floor:
            same_floor = [n for n in ids if floor_of[n] == floor_of[vp] and n in official]
        if not same_floor:
            same_floor = [n for n in ids if n in official]
        if not same_floor:
            region[vp], how[vp] = 0, "derived"
            continue
        nearest = min(same_floor, key=lambda n: math.dist(positions[vp], positions[n]))
        region[vp], how[vp] = official[nearest], "derived"
    return region, how


def object_floor(z: float, floor_heights: Sequence[float]) -> int:
    """The highest floor whose height minus 0.25 m lies below z (floor 0 if none does)."""
    below = [f for f, h in enumerate(floor_heights) if h - OBJECT_FLOOR_MARGIN_M < z]
    return max(below) if below else 0


def nearest_viewpoint(
    position: Position, candidates: Sequence[Viewpoint]
) -> tuple[Viewpoint, float]:
    """The candidate nearest to a point (3-D distance), and that distance."""
    best = min(candidates, key=lambda vp: math.dist(position, vp.position))
    return best, math.dist(position, best.position)


def object_region(
    position: Position,
    floor: int,
    views: Mapping[str, ObjectViews],
    listed: Sequence[str],
    viewpoints: Sequence[Viewpoint],
) -> tuple[int, str]:
    """(region, rule) of an object: largest view, else nearest listing, else nearest viewpoint."""
    by_id = {vp.id: vp for vp in viewpoints}
    if views:
        best = max(views, key=lambda vp: views[vp].largest_area())
        return by_id[best].region, "largest_view"
    if listed:
        vp, _ = nearest_viewpoint(position, [by_id[v] for v in listed])
        return vp.region, "nearest_listed_viewpoint"
    on_floor = [vp for vp in viewpoints if vp.floor == floor] or list(viewpoints)
    vp, _ = nearest_viewpoint(position, on_floor)
    return vp.region, "nearest_viewpoint"
