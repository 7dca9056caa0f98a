"""Seeded synthetic houses with the same `House` interface as the real ones.

A generated house has floors of rooms laid out in a row, a few viewpoints per room joined into
a connected graph, doors between neighbouring rooms, a stairs room between floors (edges with a
vertical component, as in Matterport houses) and objects whose per-view boxes come from a
pinhole projection into MatterSim's 36 discrete views (640×480, vfov 60°). Objects are seen
from their own room and, through doors, from the next room: exactly the ambiguity the dialog
agent has to learn about. Used by fast tests, demos and domain-shift studies; no data needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gvdn.world import derive
from gvdn.world.house import (
    IMAGE_HEIGHT_PX,
    IMAGE_WIDTH_PX,
    N_ELEVATIONS,
    N_HEADINGS,
    VFOV_DEG,
    House,
    HouseObject,
    ObjectViews,
    Position,
    Room,
    Viewpoint,
)
from gvdn.world.navigation import elevation_deg, heading_deg
from gvdn.world.rooms import LABEL_TO_CODE

CAMERA_HEIGHT_M = 1.5
FLOOR_HEIGHT_M = 3.0
ROOM_SIZE_M = 5.0
MAX_VISIBLE_DISTANCE_M = 4.0
FOCAL_PX = (IMAGE_HEIGHT_PX / 2) / math.tan(math.radians(VFOV_DEG / 2))

ROOM_LABELS = (
    "kitchen",
    "living room",
    "bedroom",
    "bathroom",
    "office",
    "hallway",
    "lounge",
    "dining room",
)
CATEGORIES = (
    "sofa", "lamp", "fireplace", "bed", "sink", "toilet", "mirror", "plant", "picture",
    "clock", "table", "chair", "shelf", "television", "rug", "curtain", "stove",
    "refrigerator", "bathtub", "desk", "piano", "vase", "cabinet", "pillow", "statue",
    "shower", "towel", "oven", "bench", "bookshelf",
)  # fmt: skip


@dataclass(frozen=True)
class PlacedObject:
    """An object to place: category, room index and centre; size is its radius in metres."""

    category: str
    room: int
    position: Position
    size_m: float = 0.4


def generate_house(
    seed: int = 0,
    *,
    n_floors: int = 2,
    rooms_per_floor: int = 3,
    viewpoints_per_room: int = 3,
    objects_per_room: int = 4,
    n_categories: int = 12,
    name: str | None = None,
) -> House:
    """Generate a seeded synthetic house (same seed, same house).

    Categories are drawn from a fixed list of common words (all in GloVe's vocabulary); about
    a third of the objects share a category with another room so that informing them is
    ambiguous, the rest are single-instance (targets).
    """
    if n_floors < 1 or rooms_per_floor < 1 or viewpoints_per_room < 1:
        raise ValueError("a house needs at least one floor, room and viewpoint per room")
    rng = np.random.default_rng(seed)
    vocabulary = [str(c) for c in rng.permutation(CATEGORIES)[: max(2, n_categories)]]
    layout = _layout(rng, n_floors, rooms_per_floor, viewpoints_per_room)
    objects = []
    for room, (x0, y0, floor) in enumerate(layout.room_origins):
        for _ in range(objects_per_room):
            category = vocabulary[int(rng.integers(len(vocabulary)))]
            pos = (
                x0 + float(rng.uniform(0.5, ROOM_SIZE_M - 0.5)),
                y0 + float(rng.uniform(0.5, ROOM_SIZE_M - 0.5)),
                floor * FLOOR_HEIGHT_M + float(rng.uniform(0.3, 2.2)),
            )
            objects.append(PlacedObject(category, room, pos, float(rng.uniform(0.2, 0.6))))
    return build_house(
        name or f"procedural-{seed}",
        layout.viewpoint_positions,
        layout.viewpoint_rooms,
        layout.edges,
        layout.room_labels,
        objects,
        layout.doors,
    )


@dataclass(frozen=True)
class _Layout:
    room_origins: list[tuple[float, float, int]]
    room_labels: list[str]
    viewpoint_positions: list[Position]
    viewpoint_rooms: list[int]
    edges: list[tuple[int, int]]
    doors: set[tuple[int, int]]


def _layout(
    rng: np.random.Generator, n_floors: int, rooms_per_floor: int, per_room: int
) -> _Layout:
    origins: list[tuple[float, float, int]] = []
    labels: list[str] = []
    positions: list[Position] = []
    rooms: list[int] = []
    edges: list[tuple[int, int]] = []
    doors: set[tuple[int, int]] = set()
    first_vp_of_floor: list[int] = []
    for floor in range(n_floors):
        for r in range(rooms_per_floor):
            room = len(origins)
            origins.append((r * ROOM_SIZE_M, 0.0, floor))
            labels.append(ROOM_LABELS[room % len(ROOM_LABELS)])
            members = _room_viewpoints(rng, origins[-1], per_room)
            start = len(positions)
            positions.extend(members)
            rooms.extend([room] * len(members))
            edges.extend(_connect(members, start))
            if r == 0:
                first_vp_of_floor.append(start)
            if r > 0:  # a door to the previous room: its nearest pair of viewpoints
                prev = [i for i, rm in enumerate(rooms) if rm == room - 1]
                here = list(range(start, len(positions)))
                a, b = min(
                    ((i, j) for i in prev for j in here),
                    key=lambda ij: math.dist(positions[ij[0]], positions[ij[1]]),
                )
                edges.append((a, b))
                doors.update({(room - 1, room), (room, room - 1)})
    for floor in range(n_floors - 1):  # a stairs room with two steps between floors
        room = len(origins)
        origins.append((-ROOM_SIZE_M, 0.0, floor))
        labels.append("stairs")
        low, high = first_vp_of_floor[floor], first_vp_of_floor[floor + 1]
        z0 = floor * FLOOR_HEIGHT_M + CAMERA_HEIGHT_M
        steps = [(-1.5, 2.0, z0 + 1.0), (-3.0, 2.0, z0 + 2.0)]
        start = len(positions)
        positions.extend(steps)
        rooms.extend([room, room])
        edges.extend([(low, start), (start, start + 1), (start + 1, high)])
        doors.update({(room, rooms[low]), (rooms[low], room)})
    return _Layout(origins, labels, positions, rooms, edges, doors)


def _room_viewpoints(
    rng: np.random.Generator, origin: tuple[float, float, int], n: int
) -> list[Position]:
    x0, y0, floor = origin
    z = floor * FLOOR_HEIGHT_M + CAMERA_HEIGHT_M
    out: list[Position] = []
    while len(out) < n:
        p = (
            x0 + float(rng.uniform(0.8, ROOM_SIZE_M - 0.8)),
            y0 + float(rng.uniform(0.8, ROOM_SIZE_M - 0.8)),
            z,
        )
        if all(math.dist(p, q) > 1.0 for q in out) or rng.random() < 0.05:
            out.append(p)
    return out


def _connect(members: list[Position], start: int) -> list[tuple[int, int]]:
    """Edges within a room: a nearest-neighbour chain (connected) plus pairs within 3 m."""
    edges = set()
    for i in range(1, len(members)):
        j = min(range(i), key=lambda k: math.dist(members[i], members[k]))
        edges.add((start + j, start + i))
    for i in range(len(members)):
        for j in range(i + 1, len(members)):
            if math.dist(members[i], members[j]) < 3.0:
                edges.add((start + i, start + j))
    return sorted(edges)


def build_house(
    name: str,
    positions: list[Position],
    viewpoint_rooms: list[int],
    edges: list[tuple[int, int]],
    room_labels: list[str],
    objects: list[PlacedObject],
    doors: set[tuple[int, int]] | None = None,
) -> House:
    """Assemble a `House` from explicit geometry; boxes come from projecting each object.

    An object is seen from viewpoints of its own room and of rooms joined to it by a door
    (``doors`` holds room pairs), within 4 m; its region then follows the real data's rule
    (the room of the viewpoint from which it appears largest). A viewpoint's line of sight
    (connectivity's ``visible``) is every other viewpoint of its room and of the rooms joined
    to it by a door on its floor.
    """
    doors = doors or set()
    ids = [f"{name}-vp{i:03d}" for i in range(len(positions))]
    neighbors: dict[str, list[str]] = {vp: [] for vp in ids}
    for a, b in edges:
        neighbors[ids[a]].append(ids[b])
        neighbors[ids[b]].append(ids[a])
    floor_z = {vp: positions[i][2] - CAMERA_HEIGHT_M for i, vp in enumerate(ids)}
    n_levels = len({round(z / FLOOR_HEIGHT_M) for z in floor_z.values()})
    floor_of, heights = derive.floors(floor_z, ids, n_levels)
    line_of_sight = {  # as connectivity's `visible`: own room, rooms through a door
        vp: tuple(
            other
            for j, other in enumerate(ids)
            if j != i
            and (
                viewpoint_rooms[j] == viewpoint_rooms[i]
                or (
                    (viewpoint_rooms[i], viewpoint_rooms[j]) in doors
                    and floor_of[other] == floor_of[vp]
                )
            )
        )
        for i, vp in enumerate(ids)
    }
    viewpoints = tuple(
        Viewpoint(
            id=vp,
            position=positions[i],
            camera_height_m=CAMERA_HEIGHT_M,
            floor_z=floor_z[vp],
            floor=floor_of[vp],
            region=viewpoint_rooms[i],
            region_source="procedural",
            neighbors=tuple(sorted(set(neighbors[vp]))),
            line_of_sight=line_of_sight[vp],
        )
        for i, vp in enumerate(ids)
    )
    house_objects = []
    for oid, placed in enumerate(objects):
        views = _project_object(placed, viewpoints, doors)
        floor = derive.object_floor(placed.position[2], heights)
        region, method = derive.object_region(placed.position, floor, views, [], viewpoints)
        if not views:
            region, method = placed.room, "placed"
        house_objects.append(
            HouseObject(oid, placed.category, placed.position, floor, region, method, views)
        )
    rooms = []
    for room, label in enumerate(room_labels):
        members = [vp for vp in viewpoints if vp.region == room]
        rooms.append(
            Room(
                id=room,
                label=label,
                label_code=LABEL_TO_CODE.get(label),
                label_source="procedural",
                floor=members[0].floor if members else None,
                viewpoints=tuple(vp.id for vp in members),
            )
        )
    return House(name, name, viewpoints, tuple(rooms), tuple(house_objects), heights)


def _project_object(
    placed: PlacedObject, viewpoints: tuple[Viewpoint, ...], doors: set[tuple[int, int]]
) -> dict[str, ObjectViews]:
    out: dict[str, ObjectViews] = {}
    for vp in viewpoints:
        if vp.region != placed.room and (vp.region, placed.room) not in doors:
            continue
        dist = math.dist(vp.position, placed.position)
        if dist > MAX_VISIBLE_DISTANCE_M or dist < 1e-6:
            continue
        indices, boxes = [], []
        for e in range(N_ELEVATIONS):
            for h in range(N_HEADINGS):
                box = project_box(vp.position, h, e, placed.position, placed.size_m)
                if box is not None:
                    indices.append(12 * e + h)
                    boxes.append(box)
        if indices:
            out[vp.id] = ObjectViews(tuple(indices), tuple(boxes))
    return out


def project_box(
    camera: Position, heading_index: int, elevation_index: int, centre: Position, radius_m: float
) -> tuple[int, int, int, int] | None:
    """The 640×480 box of a sphere seen from a discrete view, or None if out of view."""
    dx, dy, dz = (centre[i] - camera[i] for i in range(3))
    heading = math.radians(heading_deg(heading_index))
    elevation = math.radians(elevation_deg(elevation_index))
    # camera frame: forward f, right r, up u (heading clockwise from +y)
    fx, fy = math.sin(heading), math.cos(heading)
    forward = (fx * math.cos(elevation), fy * math.cos(elevation), math.sin(elevation))
    right = (fy, -fx, 0.0)
    up = (-fx * math.sin(elevation), -fy * math.sin(elevation), math.cos(elevation))
    depth = dx * forward[0] + dy * forward[1] + dz * forward[2]
    if depth < 0.3:
        return None
    x = IMAGE_WIDTH_PX / 2 + FOCAL_PX * (dx * right[0] + dy * right[1]) / depth
    y = IMAGE_HEIGHT_PX / 2 - FOCAL_PX * (dx * up[0] + dy * up[1] + dz * up[2]) / depth
    half = FOCAL_PX * radius_m / depth
    x0, x1 = max(0.0, x - half), min(float(IMAGE_WIDTH_PX), x + half)
    y0, y1 = max(0.0, y - half), min(float(IMAGE_HEIGHT_PX), y + half)
    if x1 - x0 < 1 or y1 - y0 < 1:
        return None
    return (int(x0), int(y0), max(1, int(x1 - x0)), max(1, int(y1 - y0)))
