"""The ``scene`` visual features: what a camera at the pose would show, from real geometry.

**Not pixels.** Matterport3D images are licence-gated, so this feature is computed from what
the run's perception sees (`gvdn.world.perception`), from the house's real geometry and, for
appearance, from a seeded stand-in. It has the same dimension in every house (no per-house
vocabulary), so networks can be trained across houses. Its parts, in order (`PARTS`):

============  ====  =================================================================
objects        3×P  per image column (left / centre / right third): the box-area-weighted
                    mean word vector of the categories seen there, GloVe projected to
                    P = 32 dimensions by one fixed orthonormal matrix
coverage         3  per column: sqrt of the fraction of it covered by seen boxes (≤ 1)
in sight       4×3  viewpoints in line of sight (connectivity ``visible``) in the camera's
                    horizontal field of view: soft counts per horizontal image bin (4)
                    × horizontal distance (< 2 m, 2–4 m, > 4 m)
navigable        4  unobstructed neighbours where ``forward`` looks for them (within
                    MatterSim's half horizontal field of view, 40°), soft counts per
                    horizontal image bin (the outermost bins take the few beyond the image)
stuff          4×2  every Matterport object (named or not) that the line-of-sight rules
                    of docs/design.md §4a let the camera see: soft counts per horizontal image bin
                    × distance (< 3 m, ≥ 3 m); a camera sees unnamed things too
room ahead       2  where the robot's room lies relative to the view: (cos, sin) of the
                    horizontal angle from the heading to the centre of the room's objects
                    (named or not; its viewpoints' centre if it has none), scaled by
                    ``1 − exp(−distance / 2 m)``: an image shows whether it looks into the
                    room or past its side; it also keeps apart two views that see nothing
elevation        3  one-hot camera pitch (−30°, 0°, +30°): an image shows where the
                    horizon is
appearance      16  **a stand-in, not data**: how the place looks (floors, walls, light),
                    which real pixels carry and no public file does. A fixed pseudo-random
                    field per room (seeded by scan and region), smooth in the viewpoint's
                    position (random Fourier features, length scale 3 m), the same for
                    every view of a viewpoint: nearby spots of one room look alike, rooms
                    look different. Without it the agent cannot tell apart places whose
                    geometry in view is alike (measured in ``docs/perception.md``)
============  ====  =================================================================

Counts go through ``1 − exp(−n)`` so they stay in [0, 1]. Neighbouring headings share most of
their image and so most of their feature (the ``semantic`` provider gives every view an
unrelated random code instead). Soft bins split a point between the two nearest bin centres
(linear weights), so a 30° turn moves the layout smoothly across the bins.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gvdn.world.glove import GLOVE_DIM, embed
from gvdn.world.house import IMAGE_AREA_PX, IMAGE_WIDTH_PX, N_VIEWS, House
from gvdn.world.navigation import COS_HALF_HFOV
from gvdn.world.perception import (
    FOCAL_PX,
    VIEW_FORWARD,
    VIEW_RIGHT,
    Perception,
    in_image,
    line_of_sight_matrix,
    make_perception,
    nearest_viewpoints,
    project,
    sightings,
)

WORD_DIM = 32
"""GloVe components kept per column after the fixed projection"""
N_COLUMNS = 3
N_BINS = 4
"""horizontal bins of the layout parts"""
IN_SIGHT_DISTANCES_M = (2.0, 4.0)
"""bin edges (metres, horizontal) of the viewpoints in line of sight"""
STUFF_DISTANCES_M = (3.0,)
"""bin edges (metres) of the objects in view"""
PROJECTION_SEED = 20240
APPEARANCE_DIM = 16
APPEARANCE_LENGTH_M = 3.0
"""length scale of the appearance field: spots this far apart in one room correlate ~0.6"""
_SIZES = {
    "objects": N_COLUMNS * WORD_DIM,
    "coverage": N_COLUMNS,
    "in sight": N_BINS * (len(IN_SIGHT_DISTANCES_M) + 1),
    "navigable": N_BINS,
    "stuff": N_BINS * (len(STUFF_DISTANCES_M) + 1),
    "room ahead": 2,
    "elevation": 3,
    "appearance": APPEARANCE_DIM,
}
PARTS: dict[str, slice] = {}
"""part name → its columns in the feature (the table in the module docstring)"""
_start = 0
for _name, _size in _SIZES.items():
    PARTS[_name] = slice(_start, _start + _size)
    _start += _size
SCENE_DIM = _start
ROOM_SCALE_M = 2.0
_HALF_WIDTH_PX = IMAGE_WIDTH_PX / 2


def word_projection() -> NDArray[np.float64]:
    """The fixed ``(50, WORD_DIM)`` orthonormal projection of GloVe (same in every house)."""
    rng = np.random.default_rng(PROJECTION_SEED)
    q, _ = np.linalg.qr(rng.standard_normal((GLOVE_DIM, WORD_DIM)))
    return q


@dataclass(frozen=True)
class SceneFeatures:
    """Objects by image column and the layout in view (see the module docstring).

    ``appearance=False`` (provider name ``scene:no-appearance``) leaves out the appearance
    stand-in: geometry and sightings only, 128 floats (for ablations)."""

    appearance: bool = True
    name: str = "scene"

    def dim(self, house: House | None = None) -> int:
        """Feature size: the same in every house (144; 128 without the appearance part)."""
        return SCENE_DIM if self.appearance else PARTS["appearance"].start

    def table(
        self, house: House, perception: str | Perception | None = None
    ) -> NDArray[np.float32]:
        """The ``(n_poses, SCENE_DIM)`` table."""
        perception = make_perception(perception)
        parts = [
            *object_columns(house, perception),
            layout_in_sight(house),
            layout_navigable(house),
            layout_stuff(house, perception),
            room_ahead(house),
            np.tile(np.repeat(np.eye(3), 12, axis=0), (house.n_viewpoints, 1)),
        ]
        if self.appearance:
            parts.append(appearance_field(house))
        return np.concatenate(parts, axis=1).astype(np.float32)


def object_columns(
    house: House, perception: Perception
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(words ``(n_poses, 3·P)``, coverage ``(n_poses, 3)``) from the perception's boxes."""
    seen = sightings(house, perception)
    n = house.n_poses
    words = np.zeros((n, N_COLUMNS, WORD_DIM))
    weight = np.zeros((n, N_COLUMNS))
    if len(seen):
        categories = sorted({str(house.objects[o].category) for o in seen.object_id.tolist()})
        code = {c: i for i, c in enumerate(categories)}
        vectors = np.stack([embed(c) for c in categories]).astype(np.float64) @ word_projection()
        rows = np.array([code[str(house.objects[o].category)] for o in seen.object_id.tolist()])
        x, w, h = seen.box[:, 0], seen.box[:, 2], seen.box[:, 3]
        width = IMAGE_WIDTH_PX / N_COLUMNS
        for c in range(N_COLUMNS):
            overlap = np.clip(
                np.minimum(x + w, (c + 1) * width) - np.maximum(x, c * width), 0, None
            )
            share = overlap * h / (IMAGE_AREA_PX / N_COLUMNS)  # fraction of the column covered
            np.add.at(weight[:, c], seen.pose, share)
            np.add.at(words[:, c], seen.pose, share[:, None] * vectors[rows])
    total = weight[:, :, None]
    words = np.divide(words, total, out=np.zeros_like(words), where=total > 0)
    return words.reshape(n, -1), np.sqrt(np.minimum(weight, 1.0))


def soft_bins(u: NDArray[np.float64], n_bins: int = N_BINS) -> tuple[NDArray, NDArray, NDArray]:
    """Split image columns ``u`` (pixels) between the two nearest of ``n_bins`` bin centres:
    (lower bin, upper bin, weight of the upper bin)."""
    position = np.clip(u / IMAGE_WIDTH_PX * n_bins - 0.5, 0, n_bins - 1)
    low = np.floor(position).astype(np.int64)
    high = np.minimum(low + 1, n_bins - 1)
    return low, high, position - low


def _accumulate(
    out: NDArray[np.float64],
    pose: NDArray[np.int64],
    u: NDArray[np.float64],
    distance_bin: NDArray[np.int64],
) -> None:
    low, high, up = soft_bins(u)
    np.add.at(out, (pose, distance_bin * N_BINS + low), 1 - up)
    np.add.at(out, (pose, distance_bin * N_BINS + high), up)


def _horizontal_view(
    offsets: NDArray[np.float64], forward_rule: bool
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Horizontal image column of points at ``offsets`` ``(k, 3)`` in the 12 headings (pitch
    ignored, as MatterSim's ``forward`` does), and whether it is in view: inside the image, or
    with ``forward_rule`` within MatterSim's half horizontal fov (``cos(angle) >= cos(40°)``);
    both ``(k, 36)``, repeated for the three elevations."""
    flat = offsets.copy()
    flat[:, 2] = 0.0
    level = slice(12, 24)  # elevation index 1: the level camera
    depth = flat @ VIEW_FORWARD[level].T
    across = flat @ VIEW_RIGHT[level].T
    safe = np.where(depth > 0, depth, 1.0)
    u = _HALF_WIDTH_PX + FOCAL_PX * across / safe
    if forward_rule:
        horizontal = np.maximum(np.hypot(flat[:, 0], flat[:, 1]), 1e-12)[:, None]
        inside = (horizontal > 1e-9) & (depth / horizontal >= COS_HALF_HFOV)
    else:
        inside = (depth > 0) & (u >= 0) & (u < IMAGE_WIDTH_PX)
    return np.tile(u, 3), np.tile(inside, 3)


def _viewpoint_layout(
    house: House, links: NDArray[np.bool_], edges_m: tuple[float, ...], forward_rule: bool
) -> NDArray[np.float64]:
    """Soft counts of linked viewpoints per horizontal bin × distance bin, for every pose."""
    positions = np.array([vp.position for vp in house.viewpoints], dtype=np.float64)
    out = np.zeros((house.n_poses, N_BINS * (len(edges_m) + 1)))
    src, dst = np.nonzero(links)
    if src.size:
        offsets = positions[dst] - positions[src]
        u, inside = _horizontal_view(offsets, forward_rule)
        dist_bin = np.searchsorted(edges_m, np.hypot(offsets[:, 0], offsets[:, 1]))
        k, view = np.nonzero(inside)
        _accumulate(out, src[k] * N_VIEWS + view, u[k, view], dist_bin[k])
    return 1.0 - np.exp(-out)


def layout_in_sight(house: House) -> NDArray[np.float64]:
    """Viewpoints in line of sight, by horizontal bin × horizontal distance."""
    return _viewpoint_layout(house, line_of_sight_matrix(house), IN_SIGHT_DISTANCES_M, False)


def layout_navigable(house: House) -> NDArray[np.float64]:
    """Unobstructed neighbours, by horizontal bin."""
    links = np.zeros((house.n_viewpoints, house.n_viewpoints), dtype=bool)
    for i, vp in enumerate(house.viewpoints):
        links[i, [house.viewpoint_index[n] for n in vp.neighbors]] = True
    return _viewpoint_layout(house, links, (), True)


def layout_stuff(house: House, perception: Perception) -> NDArray[np.float64]:
    """Every object the camera could see by the line-of-sight rules (range, occlusion
    stand-in, centre in the image), named or not, by horizontal bin × distance."""
    out = np.zeros((house.n_poses, N_BINS * (len(STUFF_DISTANCES_M) + 1)))
    if not house.objects:
        return out
    positions = np.array([vp.position for vp in house.viewpoints], dtype=np.float64)
    centres = np.array([o.position for o in house.objects], dtype=np.float64)
    nearest = nearest_viewpoints(house, [o.id for o in house.objects])
    sees = line_of_sight_matrix(house)
    offsets = centres[None, :, :] - positions[:, None, :]
    distance = np.linalg.norm(offsets, axis=-1)
    own = nearest[None, :] == np.arange(house.n_viewpoints)[:, None]
    vi, oi = np.nonzero((distance <= perception.range_m) & (sees[:, nearest] | own))
    u, v, depth = project(offsets[vi, oi])
    k, view = np.nonzero((depth > 0) & in_image(u, v))
    dist_bin = np.searchsorted(STUFF_DISTANCES_M, distance[vi[k], oi[k]])
    _accumulate(out, vi[k] * N_VIEWS + view, u[k, view], dist_bin)
    return 1.0 - np.exp(-out)


def room_ahead(house: House) -> NDArray[np.float64]:
    """(cos, sin) of the angle from each view's heading to its room's centre, × ``1 −
    exp(−d / 2 m)`` (d: horizontal distance to that centre); positive sin: to the right."""
    positions = np.array([vp.position for vp in house.viewpoints], dtype=np.float64)
    centres = {}
    for room, ids in house.room_objects.items():
        points = [house.objects[i].position for i in ids]
        if not points:
            points = [house.viewpoint(v).position for v in house.rooms[room].all_viewpoints]
        centres[room] = np.mean(points, axis=0) if points else None
    out = np.zeros((house.n_poses, 2))
    headings = np.radians(30.0 * (np.arange(N_VIEWS) % 12))
    for v, vp in enumerate(house.viewpoints):
        centre = centres.get(vp.region)
        if centre is None:
            continue
        dx, dy = centre[0] - positions[v, 0], centre[1] - positions[v, 1]
        bearing = np.arctan2(dx, dy)  # clockwise from +y, like headings
        scale = 1.0 - np.exp(-np.hypot(dx, dy) / ROOM_SCALE_M)
        relative = bearing - headings
        out[v * N_VIEWS : (v + 1) * N_VIEWS] = scale * np.stack(
            [np.cos(relative), np.sin(relative)], axis=1
        )
    return out


def appearance_field(
    house: House, dim: int = APPEARANCE_DIM, length_m: float = APPEARANCE_LENGTH_M
) -> NDArray[np.float64]:
    """The appearance stand-in: per room r a random Fourier feature map
    ``sqrt(2) cos(W_r x + b_r)`` of the viewpoint's position x, ``W_r ~ N(0, 1/length²)``,
    ``b_r ~ U(0, 2π)``, seeded by sha256(scan, region); every view of a viewpoint shares it."""
    out = np.zeros((house.n_poses, dim))
    for v, vp in enumerate(house.viewpoints):
        digest = hashlib.sha256(f"{house.scan}/region {vp.region}".encode()).digest()
        rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
        weights = rng.standard_normal((dim, 3)) / length_m
        phases = rng.uniform(0.0, 2 * np.pi, dim)
        out[v * N_VIEWS : (v + 1) * N_VIEWS] = np.sqrt(2.0) * np.cos(
            weights @ np.asarray(vp.position) + phases
        )
    return out
