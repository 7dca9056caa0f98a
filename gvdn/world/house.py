"""The `House` model: viewpoints, navigation edges, rooms (Matterport regions) and objects.

A house is plain immutable data. Loaders (`gvdn.world.loaders`) build it from the public
MatterSim / REVERIE / CVDN files, `gvdn.world.procedural` generates synthetic ones; everything
downstream (navigation tables, features, the operator) reads only this interface.

Conventions (the same as MatterSim, REVERIE and the R2R feature files):
  * positions are metres in the Matterport world frame, z up (camera centre);
  * a view index is ``12 * elevation_index + heading_index``; heading = 30° · index clockwise
    from +y; elevation index 0 = −30°, 1 = 0°, 2 = +30°;
  * a 2-D box is ``(x, y, w, h)`` in a 640×480 image with a 60° vertical field of view.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from gvdn.errors import UnknownViewpointError

N_HEADINGS = 12
N_ELEVATIONS = 3
N_VIEWS = N_HEADINGS * N_ELEVATIONS
IMAGE_WIDTH_PX = 640
IMAGE_HEIGHT_PX = 480
VFOV_DEG = 60.0
IMAGE_AREA_PX = IMAGE_WIDTH_PX * IMAGE_HEIGHT_PX

Box = tuple[int, int, int, int]
Position = tuple[float, float, float]


@dataclass(frozen=True)
class Viewpoint:
    """A MatterSim panorama location the robot can stand at."""

    id: str
    position: Position
    """camera centre (pose[3], pose[7], pose[11]) in metres"""
    camera_height_m: float
    floor_z: float
    """position z minus the camera height"""
    floor: int
    region: int
    """Matterport region index of the room this viewpoint lies in"""
    region_source: str
    """``"cvdn"`` (official), ``"panorama_to_region"`` or ``"derived"``"""
    neighbors: tuple[str, ...]
    """unobstructed neighbours, sorted by id"""
    line_of_sight: tuple[str, ...] = ()
    """viewpoints in line of sight from this one (connectivity's ``visible`` row: MatterSim's
    mesh-based viewpoint-to-viewpoint visibility), sorted by id; perception's occlusion test"""


@dataclass(frozen=True)
class Room:
    """A Matterport region (a room), possibly without any viewpoint."""

    id: int
    label: str | None
    label_code: str | None
    """Matterport's one-letter region code (a bathroom, b bedroom, k kitchen, ...)"""
    label_source: str | None
    """where the label comes from: mele, matterport_region_classification, panorama_to_region"""
    floor: int | None
    viewpoints: tuple[str, ...]
    """viewpoints placed here by the official region data"""
    derived_viewpoints: tuple[str, ...] = ()
    """viewpoints without an official region, placed here by the derivation rule"""

    @property
    def all_viewpoints(self) -> tuple[str, ...]:
        """Official and derived viewpoints together."""
        return self.viewpoints + self.derived_viewpoints

    @property
    def name(self) -> str:
        """A readable name: the label, or ``region <id>`` where no label is known."""
        return self.label if self.label else f"region {self.id}"


@dataclass(frozen=True)
class ObjectViews:
    """The views of one viewpoint from which an object is annotated, with one box per view."""

    view_indices: tuple[int, ...]
    boxes: tuple[Box, ...]

    def largest_area(self) -> int:
        """Area in pixels of the largest single box."""
        return max((w * h for _, _, w, h in self.boxes), default=0)


@dataclass(frozen=True)
class HouseObject:
    """A Matterport object instance."""

    id: int
    category: str | None
    """REVERIE name with ``#`` replaced by a space; None where no public category exists"""
    position: Position
    floor: int
    region: int
    region_method: str
    """which rule gave the region: largest_view, nearest_listed_viewpoint, nearest_viewpoint"""
    views: Mapping[str, ObjectViews] = field(default_factory=dict)
    listed_without_views: tuple[str, ...] = ()


@dataclass(frozen=True)
class House:
    """One house: its viewpoints (in a fixed order), rooms and objects."""

    name: str
    scan: str
    viewpoints: tuple[Viewpoint, ...]
    rooms: tuple[Room, ...]
    objects: tuple[HouseObject, ...]
    floor_heights_m: tuple[float, ...]
    """floor height (median floor_z of its viewpoints) of floors 0, 1, ... bottom-up"""
    split: str | None = None
    """Matterport3D split of the scan (``train`` / ``val`` / ``test``, from sstk-metadata);
    None for generated houses and scans the metadata does not list"""
    cache: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    """tables derived from the house (navigation, distances, features), built once on demand"""

    # Derived look-ups, computed once ----------------------------------------------------------

    @cached_property
    def viewpoint_index(self) -> dict[str, int]:
        """Viewpoint id → its position in `viewpoints` (the index used by every table)."""
        return {vp.id: i for i, vp in enumerate(self.viewpoints)}

    @cached_property
    def categories(self) -> dict[str, tuple[int, ...]]:
        """Category → ids of its objects, categories sorted by name (the house vocabulary)."""
        out: dict[str, list[int]] = {}
        for obj in self.objects:
            if obj.category is not None:
                out.setdefault(obj.category, []).append(obj.id)
        return {c: tuple(out[c]) for c in sorted(out)}

    @cached_property
    def vocabulary(self) -> tuple[str, ...]:
        """The house's categories in a fixed (sorted) order."""
        return tuple(self.categories)

    @cached_property
    def n_floors(self) -> int:
        """Number of floors."""
        return len(self.floor_heights_m)

    @property
    def n_viewpoints(self) -> int:
        """Number of viewpoints."""
        return len(self.viewpoints)

    @property
    def n_poses(self) -> int:
        """Number of poses (viewpoint × 36 views)."""
        return len(self.viewpoints) * N_VIEWS

    def viewpoint(self, viewpoint_id: str) -> Viewpoint:
        """Return the viewpoint with this id."""
        try:
            return self.viewpoints[self.viewpoint_index[viewpoint_id]]
        except KeyError:
            raise UnknownViewpointError(
                f"viewpoint {viewpoint_id!r} is not in {self.name} (scan {self.scan})"
            ) from None

    def room_of(self, viewpoint_id: str) -> Room:
        """Return the room a viewpoint lies in."""
        return self.rooms[self.viewpoint(viewpoint_id).region]

    @cached_property
    def objects_visible(self) -> dict[str, tuple[int, ...]]:
        """Viewpoint id → ids of the objects annotated in at least one of its views."""
        out: dict[str, list[int]] = {vp.id: [] for vp in self.viewpoints}
        for obj in self.objects:
            for vp_id in obj.views:
                out[vp_id].append(obj.id)
        return {vp: tuple(sorted(ids)) for vp, ids in out.items()}

    @cached_property
    def room_objects(self) -> dict[int, tuple[int, ...]]:
        """Room id → ids of the objects lying in it."""
        out: dict[int, list[int]] = {room.id: [] for room in self.rooms}
        for obj in self.objects:
            out[obj.region].append(obj.id)
        return {r: tuple(ids) for r, ids in out.items()}

    @cached_property
    def room_categories(self) -> dict[int, frozenset[str]]:
        """Room id → the categories of the objects lying in it (what the operator's map holds)."""
        return {
            r: frozenset(c for c in (self.objects[i].category for i in ids) if c is not None)
            for r, ids in self.room_objects.items()
        }
