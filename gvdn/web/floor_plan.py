"""The house plan the operator's page draws: what the operator knows, never the robot's pose.

Rooms get outlines from their viewpoints: each viewpoint owns the part of a disc of radius
`CELL_RADIUS_M` around it that is nearer to it than to any other viewpoint of its floor (a
Voronoi cell clipped to the disc); a room is the union of its viewpoints' cells. The outline is
every cell edge that does not face a cell of the same room. Objects are the *named* ones (with a
category), at their centres, with the room the operator's map puts them in (§1: the room of the
viewpoint from which each appears largest), which is what the simulated operator reasons with.
Both hold the dialog vocabulary only (`gvdn.dialog.vocabulary`: objects a person can place, not
``floor / other room``), so the plan a person reads and the simulated operator's map agree.
"""

from __future__ import annotations

import math
from typing import Any

from gvdn.dialog.vocabulary import OBJECTS, house_vocabulary
from gvdn.world.house import House
from gvdn.world.task import Target

CELL_RADIUS_M = 1.6
"""how far a room's outline reaches around its viewpoints (viewpoints are ~2 m apart)"""
LABEL_SPACING_M = 4.0
"""a room's name is written once per part of it, unless another part's name is this near"""
DISC_SIDES = 24
DISC = -1
"""edge label of the disc's boundary (other labels: the neighbouring viewpoint's index)"""

Point = tuple[float, float]


def house_plan(house: House, targets: list[Target], rule: str = OBJECTS) -> dict[str, Any]:
    """The JSON document of ``GET /api/houses/{house}/plan`` (see docs/operator.md): the
    objects of the dialog vocabulary under ``rule``, by room."""
    sayable = set(house_vocabulary(house, rule))
    cells = _cells(house)
    rooms = []
    for room in house.rooms:
        members = [i for i, vp in enumerate(house.viewpoints) if vp.region == room.id]
        floors = sorted({house.viewpoints[i].floor for i in members})
        outline = [seg for i in members for seg in _outline(house, i, cells[i])]
        rooms.append(
            {
                "id": room.id,
                "name": room.name,
                "floors": floors,
                "cells": [
                    {
                        "floor": house.viewpoints[i].floor,
                        "points": _rounded([p for p, _ in cells[i]]),
                    }
                    for i in members
                ],
                "outline": [{"floor": f, "from": _pt(a), "to": _pt(b)} for f, a, b in outline],
                "label_at": _label_points(house, members, cells),
                "categories": sorted(house.room_categories[room.id] & sayable),
            }
        )
    target_ids = {t.object_id: t.category for t in targets}
    objects = [
        {
            "id": obj.id,
            "category": obj.category,
            "room": obj.region,
            "floor": obj.floor,
            "at": _pt(obj.position[:2]),
            "target": obj.id in target_ids,
        }
        for obj in house.objects
        if obj.category in sayable or (obj.category is not None and obj.id in target_ids)
    ]
    return {
        "house": house.name,
        "scan": house.scan,
        "floors": [
            {"index": f, "height_m": round(h, 3)} for f, h in enumerate(house.floor_heights_m)
        ],
        "rooms": rooms,
        "objects": objects,
        "viewpoints": [
            {
                "id": vp.id,
                "index": i,
                "floor": vp.floor,
                "room": vp.region,
                "at": _pt(vp.position[:2]),
            }
            for i, vp in enumerate(house.viewpoints)
        ],
        "targets": [
            {
                "category": t.category,
                "object": t.object_id,
                "room": house.objects[t.object_id].region,
                "floor": house.objects[t.object_id].floor,
            }
            for t in targets
        ],
        "bounds": _bounds(house),
    }


# -- geometry -----------------------------------------------------------------------------------


def _cells(house: House) -> list[list[tuple[Point, int]]]:
    """Per viewpoint its cell as a polygon of (vertex, label of the edge starting there)."""
    xy = [vp.position[:2] for vp in house.viewpoints]
    out = []
    for i, vp in enumerate(house.viewpoints):
        cx, cy = xy[i]
        poly: list[tuple[Point, int]] = [
            (
                (
                    cx + CELL_RADIUS_M * math.cos(2 * math.pi * k / DISC_SIDES),
                    cy + CELL_RADIUS_M * math.sin(2 * math.pi * k / DISC_SIDES),
                ),
                DISC,
            )
            for k in range(DISC_SIDES)
        ]
        for j, other in enumerate(house.viewpoints):
            if j != i and other.floor == vp.floor and math.dist(xy[i], xy[j]) < 2 * CELL_RADIUS_M:
                poly = _clip(poly, xy[i], xy[j], j)
        out.append(poly)
    return out


def _clip(poly: list[tuple[Point, int]], a: Point, b: Point, label: int) -> list[tuple[Point, int]]:
    """Keep the part of a convex polygon nearer to ``a`` than to ``b`` (Sutherland–Hodgman);
    the new edge along the bisector gets ``label``."""
    nx, ny = b[0] - a[0], b[1] - a[1]
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)

    def side(p: Point) -> float:  # < 0: a's side
        return (p[0] - mid[0]) * nx + (p[1] - mid[1]) * ny

    out: list[tuple[Point, int]] = []
    n = len(poly)
    for k in range(n):
        (p, lab), (q, _) = poly[k], poly[(k + 1) % n]
        sp, sq = side(p), side(q)
        if sp <= 0:
            out.append((p, lab))
        if (sp <= 0) != (sq <= 0):
            t = sp / (sp - sq)
            cut = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
            # entering a's side: the edge from the cut continues p→q; leaving: the bisector
            out.append((cut, lab if sp > 0 else label))
    return out


def _outline(house: House, i: int, cell: list[tuple[Point, int]]) -> list[tuple[int, Point, Point]]:
    """The cell's edges that border no cell of the same room: (floor, from, to)."""
    vp = house.viewpoints[i]
    segs = []
    for k, (p, label) in enumerate(cell):
        if label != DISC and house.viewpoints[label].region == vp.region:
            continue
        segs.append((vp.floor, p, cell[(k + 1) % len(cell)][0]))
    return segs


def _label_points(
    house: House, members: list[int], cells: list[list[tuple[Point, int]]]
) -> dict[int, list[list[float]]]:
    """Per floor where to write the room's name: once per connected part of the room (cells
    that share an edge), at the part's viewpoint nearest the part's centroid, parts nearer than
    `LABEL_SPACING_M` to an earlier one left unnamed."""
    parts: list[list[int]] = []
    left = set(members)
    while left:
        stack, part = [left.pop()], []
        while stack:
            i = stack.pop()
            part.append(i)
            for _, label in cells[i]:
                if label in left:
                    left.discard(label)
                    stack.append(label)
        parts.append(part)
    out: dict[int, list[list[float]]] = {}
    for part in sorted(parts, key=min):
        pts = [house.viewpoints[i].position[:2] for i in part]
        c = (sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts))
        floor = house.viewpoints[part[0]].floor
        at = _pt(min(pts, key=lambda p: math.dist(p, c)))
        if all(math.dist(at, other) > LABEL_SPACING_M for other in out.get(floor, [])):
            out.setdefault(floor, []).append(at)
    return out


def _bounds(house: House) -> dict[int, list[float]]:
    """Per floor [min x, min y, max x, max y] of everything drawn, with a margin."""
    out: dict[int, list[float]] = {}
    for floor in range(house.n_floors):
        pts = [vp.position[:2] for vp in house.viewpoints if vp.floor == floor]
        pts += [
            o.position[:2] for o in house.objects if o.floor == floor and o.category is not None
        ]
        if not pts:
            continue
        m = CELL_RADIUS_M + 0.3
        out[floor] = [
            round(min(p[0] for p in pts) - m, 3),
            round(min(p[1] for p in pts) - m, 3),
            round(max(p[0] for p in pts) + m, 3),
            round(max(p[1] for p in pts) + m, 3),
        ]
    return out


def _pt(p: Any) -> list[float]:
    return [round(float(p[0]), 3), round(float(p[1]), 3)]


def _rounded(points: list[Point]) -> list[list[float]]:
    return [_pt(p) for p in points]
