"""What the robot sees from each pose: the perception model of docs/design.md §4a.

The paper's robot sees rendered images, so it also sees objects in other rooms through doors
and open plans. REVERIE's boxes annotate only objects within 2 m of each viewpoint, so a
perception that uses them alone never shows the robot anything misleading. Two modes:

* ``annotated``: REVERIE's boxes exactly as they are (the behaviour before docs/design.md §4a).
* ``line-of-sight`` (the default): every annotated box, plus every *named* object (one whose
  category some REVERIE box gives) that the camera of the pose can see:

  1. its centre (``objpos.json``) is within ``range_m`` (8 m) of the camera;
  2. occlusion stand-in: the object's nearest viewpoint (on the object's floor, the data
     README's ``nearest_viewpoint``) is the robot's viewpoint or in its line of sight
     (connectivity's ``visible`` row, MatterSim's mesh-based viewpoint-to-viewpoint test).
     This is a stand-in, not a renderer: see ``docs/perception.md`` for what it gets wrong;
  3. its centre projects inside the 640×480 image of the view (`project`);
  4. its box is centred on the projection and sized by the object's physical extent at its
     depth (`object_extents`), clipped to the image; boxes under ``min_box_px`` on the shorter
     side are dropped. Where REVERIE has a box of the object at the view, that box is used.

Camera (pinhole, as MatterSim renders): f = 240 / tan(30°) px at the viewpoint's position;
heading θ = 30°·h clockwise from +y, elevation φ = 30°·(e − 1); forward
F = (sin θ cos φ, cos θ cos φ, sin φ), right R = (cos θ, −sin θ, 0), up U = R × F; a point at
offset d projects, when d·F > 0, to u = 320 + f (d·R)/(d·F), v = 240 − f (d·U)/(d·F).

`sightings` computes a house's sightings once per perception and caches them on the house,
like the transition table. Everything that sees (the dialog state's visible objects, the
rule-based script's order, the features, the statistics) reads them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError, FieldError, check_ranges
from gvdn.world.house import (
    IMAGE_HEIGHT_PX,
    IMAGE_WIDTH_PX,
    N_HEADINGS,
    N_VIEWS,
    VFOV_DEG,
    Box,
    House,
)

FOCAL_PX = (IMAGE_HEIGHT_PX / 2) / math.tan(math.radians(VFOV_DEG / 2))
"""≈ 415.7 px: MatterSim's pinhole focal length for a 640×480 image with a 60° vertical fov"""
MODES = ("line-of-sight", "annotated")
SOURCES = ("annotated", "line-of-sight")
DEFAULT_RANGE_M = 8.0
DEFAULT_MIN_BOX_PX = 8
DEFAULT_EXTENT_M = 0.5


@dataclass(frozen=True)
class Perception:
    """How the robot sees: a mode and the line-of-sight mode's parameters (docs/design.md §4a)."""

    mode: str = "line-of-sight"
    """``line-of-sight`` (annotated boxes plus what the camera sees) or ``annotated``"""
    range_m: float = DEFAULT_RANGE_M
    """line-of-sight: objects whose centre is farther from the camera are not seen"""
    min_box_px: int = DEFAULT_MIN_BOX_PX
    """line-of-sight: computed boxes under this size on the shorter side are dropped"""
    default_extent_m: float = DEFAULT_EXTENT_M
    """line-of-sight: the physical size of an object whose category has no REVERIE box"""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise FieldError("mode", f"is an unknown perception {self.mode!r}: use "
                             f"{' or '.join(MODES)}")  # fmt: skip
        check_ranges(self, range_m="> 0", min_box_px=">= 0", default_extent_m="> 0")

    @property
    def name(self) -> str:
        """The mode, with the parameters that differ from the defaults (for tables, titles)."""
        changed = [
            f"{key}={value:g}"
            for key, value, default in (
                ("range_m", self.range_m, DEFAULT_RANGE_M),
                ("min_box_px", self.min_box_px, DEFAULT_MIN_BOX_PX),
                ("default_extent_m", self.default_extent_m, DEFAULT_EXTENT_M),
            )
            if value != default and self.mode == "line-of-sight"
        ]
        return self.mode + (f"({', '.join(changed)})" if changed else "")


PERCEPTIONS: dict[str, Perception] = {m: Perception(m) for m in MODES}
"""the two modes with their default parameters, by name"""
DEFAULT_PERCEPTION = PERCEPTIONS["line-of-sight"]


def make_perception(spec: str | Perception | None = None) -> Perception:
    """A perception from a name (``line-of-sight``, ``annotated``); None gives the default and
    a `Perception` passes through.

    Raises:
        ConfigError: the name is not a perception mode.
    """
    if spec is None:
        return DEFAULT_PERCEPTION
    if isinstance(spec, Perception):
        return spec
    if isinstance(spec, str) and spec in PERCEPTIONS:
        return PERCEPTIONS[spec]
    raise ConfigError(f"unknown perception {spec!r}: use {' or '.join(MODES)}")


@dataclass(frozen=True)
class Sighting:
    """One object seen in one view."""

    object_id: int
    category: str
    box: Box
    """``(x, y, w, h)`` in the 640×480 image"""
    distance_m: float
    """from the camera to the object's centre"""
    source: str
    """``annotated`` (REVERIE's box) or ``line-of-sight`` (a box computed by the camera model)"""


# -- the camera -------------------------------------------------------------------------------


def camera_axes(
    heading_index: NDArray[np.integer] | int, elevation_index: NDArray[np.integer] | int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(forward F, right R, up U) of views, each ``(..., 3)`` (docs/design.md §4a)."""
    theta = np.radians(30.0 * np.asarray(heading_index, dtype=np.float64))
    phi = np.radians(30.0 * (np.asarray(elevation_index, dtype=np.float64) - 1))
    forward = np.stack(
        [np.sin(theta) * np.cos(phi), np.cos(theta) * np.cos(phi), np.sin(phi)], axis=-1
    )
    right = np.stack([np.cos(theta), -np.sin(theta), np.zeros_like(theta)], axis=-1)
    return forward, right, np.cross(right, forward)


def _view_axes() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The axes of the 36 views in view-index order, each ``(36, 3)``."""
    views = np.arange(N_VIEWS)
    return camera_axes(views % N_HEADINGS, views // N_HEADINGS)


VIEW_FORWARD, VIEW_RIGHT, VIEW_UP = _view_axes()


def project(
    offsets: NDArray[np.floating],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Project points at ``offsets`` ``(..., 3)`` from the camera into all 36 views.

    Returns (u, v, depth), each ``(..., 36)``; u, v are meaningless where depth <= 0.
    """
    d = np.asarray(offsets, dtype=np.float64)
    depth = d @ VIEW_FORWARD.T
    safe = np.where(depth > 0, depth, 1.0)
    u = IMAGE_WIDTH_PX / 2 + FOCAL_PX * (d @ VIEW_RIGHT.T) / safe
    v = IMAGE_HEIGHT_PX / 2 - FOCAL_PX * (d @ VIEW_UP.T) / safe
    return u, v, depth


def in_image(u: NDArray[np.floating], v: NDArray[np.floating]) -> NDArray[np.bool_]:
    """Whether projected points fall inside the 640×480 image."""
    return (u >= 0) & (u < IMAGE_WIDTH_PX) & (v >= 0) & (v < IMAGE_HEIGHT_PX)


# -- the sightings of a house -----------------------------------------------------------------


def _box(row: NDArray[np.integer]) -> Box:
    """A box ``(x, y, w, h)`` of plain ints from a row of a box array."""
    return (int(row[0]), int(row[1]), int(row[2]), int(row[3]))


@dataclass(frozen=True, eq=False)
class Sightings:
    """Every sighting of a house under one perception, as columns sorted by (pose, object).

    ``start[p]:start[p + 1]`` are the rows of pose ``p`` (pose = 36 · viewpoint + view).
    """

    house: House
    perception: Perception
    pose: NDArray[np.int32]
    object_id: NDArray[np.int32]
    box: NDArray[np.int32]
    """``(n, 4)``: x, y, w, h"""
    distance_m: NDArray[np.float32]
    annotated: NDArray[np.bool_]
    """True where the box is REVERIE's"""
    start: NDArray[np.int64]
    """``(n_poses + 1,)`` row offsets by pose"""

    def __len__(self) -> int:
        return int(self.pose.size)

    def at(self, pose: int) -> list[Sighting]:
        """The sightings of one pose, by object id."""
        cats = self.house.objects
        return [
            Sighting(
                int(self.object_id[i]),
                str(cats[int(self.object_id[i])].category),
                _box(self.box[i]),
                float(self.distance_m[i]),
                SOURCES[0] if self.annotated[i] else SOURCES[1],
            )
            for i in range(int(self.start[pose]), int(self.start[pose + 1]))
        ]

    @cached_property
    def viewpoint(self) -> NDArray[np.int32]:
        """The viewpoint index of each row."""
        return (self.pose // N_VIEWS).astype(np.int32)

    @cached_property
    def area(self) -> NDArray[np.int64]:
        """Box area in pixels of each row."""
        return self.box[:, 2].astype(np.int64) * self.box[:, 3]

    @cached_property
    def seen_from(self) -> dict[int, tuple[int, ...]]:
        """Viewpoint index → ids of the objects seen in any of its views, ascending."""
        out: dict[int, set[int]] = {v: set() for v in range(self.house.n_viewpoints)}
        for v, o in zip(self.viewpoint.tolist(), self.object_id.tolist(), strict=True):
            out[v].add(o)
        return {v: tuple(sorted(ids)) for v, ids in out.items()}

    @cached_property
    def visible_categories(self) -> tuple[tuple[str, ...], ...]:
        """Per viewpoint index: the categories seen in any view, largest single box first
        (ties by name): Objs of the dialog state and the rule-based script's order."""
        best: list[dict[str, int]] = [{} for _ in range(self.house.n_viewpoints)]
        objects = self.house.objects
        for v, o, a in zip(
            self.viewpoint.tolist(), self.object_id.tolist(), self.area.tolist(), strict=True
        ):
            category = str(objects[o].category)
            best[v][category] = max(best[v].get(category, -1), a)
        return tuple(tuple(sorted(b, key=lambda c: (-b[c], c))) for b in best)

    def records(self) -> list[dict[str, Any]]:
        """Every sighting as the JSON records of ``gvdn perception --json``."""
        vps = self.house.viewpoints
        objects = self.house.objects
        return [
            {
                "viewpoint": vps[p // N_VIEWS].id,
                "view": p % N_VIEWS,
                "object": o,
                "category": objects[o].category,
                "box": box,
                "distance_m": round(d, 3),
                "source": SOURCES[0] if a else SOURCES[1],
            }
            for p, o, box, d, a in zip(
                self.pose.tolist(),
                self.object_id.tolist(),
                self.box.tolist(),
                self.distance_m.tolist(),
                self.annotated.tolist(),
                strict=True,
            )
        ]


def sightings(house: House, perception: str | Perception | None = None) -> Sightings:
    """The house's sightings under a perception, computed once and cached on the house."""
    perception = make_perception(perception)
    key = ("sightings", perception)
    if key not in house.cache:
        house.cache[key] = build_sightings(house, perception)
    return house.cache[key]


def build_sightings(house: House, perception: Perception) -> Sightings:
    """Compute the sightings (see the module docstring for the rules)."""
    vp_pos = np.array([vp.position for vp in house.viewpoints], dtype=np.float64)
    rows: dict[tuple[int, int], tuple[Box, float, bool]] = {}  # (pose, object) → row
    for obj in house.objects:
        if obj.category is None:
            continue
        centre = np.asarray(obj.position)
        for vp_id, views in obj.views.items():
            v = house.viewpoint_index[vp_id]
            distance = float(np.linalg.norm(centre - vp_pos[v]))
            for view, box in zip(views.view_indices, views.boxes, strict=True):
                rows[(v * N_VIEWS + view, obj.id)] = (box, distance, True)
    if perception.mode == "line-of-sight":
        for (pose, oid), row in _line_of_sight_rows(house, perception, vp_pos).items():
            rows.setdefault((pose, oid), row)
    return _as_columns(house, perception, rows)


def _line_of_sight_rows(
    house: House, perception: Perception, vp_pos: NDArray[np.float64]
) -> dict[tuple[int, int], tuple[Box, float, bool]]:
    """Rules 1–4 for every named object, all viewpoints and views at once."""
    named = [o for o in house.objects if o.category is not None]
    if not named:
        return {}
    centres = np.array([o.position for o in named], dtype=np.float64)
    sees = line_of_sight_matrix(house)
    nearest = nearest_viewpoints(house, [o.id for o in named])
    extents = object_extents(house, perception.default_extent_m)
    offsets = centres[None, :, :] - vp_pos[:, None, :]  # (V, O, 3)
    distance = np.linalg.norm(offsets, axis=-1)
    occlusion_ok = sees[:, nearest] | (nearest[None, :] == np.arange(house.n_viewpoints)[:, None])
    pairs = (distance <= perception.range_m) & occlusion_ok
    vi, oi = np.nonzero(pairs)
    u, v, depth = project(offsets[vi, oi])  # (P, 36)
    seen = (depth > 0) & in_image(u, v)
    width_m = np.array([extents[o.id][0] for o in named])[oi][:, None]
    height_m = np.array([extents[o.id][1] for o in named])[oi][:, None]
    safe = np.where(seen, depth, 1.0)
    half_w = FOCAL_PX * width_m / safe / 2
    half_h = FOCAL_PX * height_m / safe / 2
    x0 = np.rint(np.clip(u - half_w, 0, IMAGE_WIDTH_PX)).astype(np.int64)
    x1 = np.rint(np.clip(u + half_w, 0, IMAGE_WIDTH_PX)).astype(np.int64)
    y0 = np.rint(np.clip(v - half_h, 0, IMAGE_HEIGHT_PX)).astype(np.int64)
    y1 = np.rint(np.clip(v + half_h, 0, IMAGE_HEIGHT_PX)).astype(np.int64)
    big = np.minimum(x1 - x0, y1 - y0) >= perception.min_box_px
    out: dict[tuple[int, int], tuple[Box, float, bool]] = {}
    for p, view in zip(*np.nonzero(seen & big), strict=True):
        x, y = int(x0[p, view]), int(y0[p, view])
        box = (x, y, int(x1[p, view]) - x, int(y1[p, view]) - y)
        pose = int(vi[p]) * N_VIEWS + int(view)
        out[(pose, named[oi[p]].id)] = (box, float(distance[vi[p], oi[p]]), False)
    return out


def _as_columns(
    house: House, perception: Perception, rows: Mapping[tuple[int, int], tuple[Box, float, bool]]
) -> Sightings:
    keys = sorted(rows)
    pose = np.array([k[0] for k in keys], dtype=np.int32)
    start = np.searchsorted(pose, np.arange(house.n_poses + 1)).astype(np.int64)
    columns = [rows[k] for k in keys]
    out = Sightings(
        house=house,
        perception=perception,
        pose=pose,
        object_id=np.array([k[1] for k in keys], dtype=np.int32),
        box=np.array([c[0] for c in columns], dtype=np.int32).reshape(-1, 4),
        distance_m=np.array([c[1] for c in columns], dtype=np.float32),
        annotated=np.array([c[2] for c in columns], dtype=bool),
        start=start,
    )
    for array in (out.pose, out.object_id, out.box, out.distance_m, out.annotated, out.start):
        array.setflags(write=False)
    return out


# -- geometry the rules need ------------------------------------------------------------------


def line_of_sight_matrix(house: House) -> NDArray[np.bool_]:
    """``sees[i, j]``: viewpoint j is in the line of sight of viewpoint i (connectivity's
    ``visible``, row i; not symmetric in MatterSim's files). Cached on the house."""
    if "line_of_sight" not in house.cache:
        index = house.viewpoint_index
        sees = np.zeros((house.n_viewpoints, house.n_viewpoints), dtype=bool)
        for i, vp in enumerate(house.viewpoints):
            sees[i, [index[j] for j in vp.line_of_sight if j in index]] = True
        sees.setflags(write=False)
        house.cache["line_of_sight"] = sees
    return house.cache["line_of_sight"]


def nearest_viewpoints(house: House, object_ids: list[int]) -> NDArray[np.int64]:
    """Index of each object's nearest viewpoint on its floor (3-D distance to its centre; any
    floor when its floor has no viewpoint): the data README's ``nearest_viewpoint``."""
    vp_pos = np.array([vp.position for vp in house.viewpoints], dtype=np.float64)
    floors = np.array([vp.floor for vp in house.viewpoints])
    out = np.empty(len(object_ids), dtype=np.int64)
    for k, oid in enumerate(object_ids):
        obj = house.objects[oid]
        dist = np.linalg.norm(vp_pos - np.asarray(obj.position), axis=1)
        on_floor = floors == obj.floor
        out[k] = (
            int(np.argmin(np.where(on_floor, dist, np.inf)))
            if on_floor.any()
            else int(np.argmin(dist))
        )
    return out


def object_extents(
    house: House, default_m: float = DEFAULT_EXTENT_M
) -> dict[int, tuple[float, float]]:
    """Physical (width, height) in metres of every named object, from its REVERIE boxes.

    Each box at depth z (the centre's offset along the view's forward axis) gives
    ``(w·z/f, h·z/f)``; an object's extent is the median over its boxes; an object without a
    box takes the median of its category's objects; a category without any box, ``default_m``.
    """
    own: dict[int, tuple[float, float]] = {}
    for obj in house.objects:
        if obj.category is None or not obj.views:
            continue
        sizes = []
        for vp_id, views in obj.views.items():
            offset = np.asarray(obj.position) - np.asarray(house.viewpoint(vp_id).position)
            depth = offset @ VIEW_FORWARD.T
            for view, (_, _, w, h) in zip(views.view_indices, views.boxes, strict=True):
                if depth[view] > 0:
                    sizes.append((w * depth[view] / FOCAL_PX, h * depth[view] / FOCAL_PX))
        if sizes:
            own[obj.id] = (
                float(np.median([s[0] for s in sizes])),
                float(np.median([s[1] for s in sizes])),
            )
    by_category: dict[str, list[tuple[float, float]]] = {}
    for oid, size in own.items():
        by_category.setdefault(str(house.objects[oid].category), []).append(size)
    category_median = {
        c: (float(np.median([s[0] for s in v])), float(np.median([s[1] for s in v])))
        for c, v in by_category.items()
    }
    return {
        obj.id: own.get(obj.id) or category_median.get(obj.category, (default_m, default_m))
        for obj in house.objects
        if obj.category is not None
    }


# -- statistics -------------------------------------------------------------------------------


def perception_counts(house: House, perception: str | Perception | None = None) -> dict[str, Any]:
    """What a perception shows in a house: named objects seen, (viewpoint, object) pairs,
    pairs whose object lies in another room than the viewpoint, viewpoints that see nothing."""
    seen = sightings(house, perception)
    pairs = [(v, o) for v, ids in seen.seen_from.items() for o in ids]
    other_room = sum(house.objects[o].region != house.viewpoints[v].region for v, o in pairs)
    return {
        "perception": seen.perception.name,
        "sightings": len(seen),
        "named_objects": sum(o.category is not None for o in house.objects),
        "named_objects_seen": len({o for _, o in pairs}),
        "viewpoint_object_pairs": len(pairs),
        "pairs_in_another_room": other_room,
        "viewpoints_seeing_nothing": sum(not ids for ids in seen.seen_from.values()),
    }
