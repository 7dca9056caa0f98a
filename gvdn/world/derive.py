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

import numpy as np
from numpy.typing import NDArray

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


class ViewpointLookup:
    """A house's viewpoints indexed once for the per-object rules (by id, by floor, by position).

    `nearest` answers exactly as ``min(candidates, key=math.dist)`` would — the first of the
    nearest in candidate order — but screens the candidates with one array operation first,
    so placing every object of a 300-viewpoint scan does not cost objects × viewpoints
    Python-level distance calls.
    """

    def __init__(self, viewpoints: Sequence[Viewpoint]) -> None:
        self.viewpoints = tuple(viewpoints)
        self.by_id = {vp.id: i for i, vp in enumerate(self.viewpoints)}
        self.positions = np.array([vp.position for vp in self.viewpoints], dtype=np.float64)
        floors = np.array([vp.floor for vp in self.viewpoints], dtype=np.int64)
        self.on_floor = {int(f): np.flatnonzero(floors == f) for f in np.unique(floors)}

    def nearest(self, position: Position, candidates: NDArray[np.intp]) -> tuple[Viewpoint, float]:
        """The candidate (indices into the viewpoints) nearest to a point, and its distance."""
        squared = ((self.positions[candidates] - np.asarray(position)) ** 2).sum(axis=1)
        close = candidates[squared <= squared.min() * (1 + 1e-9) + 1e-12]
        best = min(close, key=lambda i: math.dist(position, self.viewpoints[i].position))
        return self.viewpoints[best], math.dist(position, self.viewpoints[best].position)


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
    viewpoints: Sequence[Viewpoint] | ViewpointLookup,
) -> tuple[int, str]:
    """(region, rule) of an object: largest view, else nearest listing, else nearest viewpoint.

    Pass a `ViewpointLookup` when placing many objects of one house (built once).
    """
    lookup = viewpoints if isinstance(viewpoints, ViewpointLookup) else ViewpointLookup(viewpoints)
    if views:
        best = max(views, key=lambda vp: views[vp].largest_area())
        return lookup.viewpoints[lookup.by_id[best]].region, "largest_view"
    if listed:
        indices = np.array([lookup.by_id[v] for v in listed], dtype=np.intp)
        vp, _ = lookup.nearest(position, indices)
        return vp.region, "nearest_listed_viewpoint"
    on_floor = lookup.on_floor.get(floor)
    if on_floor is None:
        on_floor = np.arange(len(lookup.viewpoints))
    vp, _ = lookup.nearest(position, on_floor)
    return vp.region, "nearest_viewpoint"
