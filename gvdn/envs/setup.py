"""Argument handling shared by the environments: houses and start poses."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gvdn.errors import ConfigError
from gvdn.world.house import N_ELEVATIONS, N_HEADINGS, House
from gvdn.world.loaders import load_house
from gvdn.world.navigation import pose_index
from gvdn.world.procedural import generate_house

_HOUSES: dict[tuple[str, str | None], House] = {}
_PROCEDURAL = re.compile(r"^procedural-(\d+)(?:-(\d+)x(\d+)x(\d+))?$")
"""``procedural-<seed>`` or ``procedural-<seed>-<floors>x<rooms per floor>x<viewpoints/room>``"""


def is_procedural(name: str) -> bool:
    """Whether a house name names a generated house (``procedural-<seed>[-FxRxV]``), not a scan."""
    return _PROCEDURAL.match(name) is not None


def resolve_house(house: str | House, data_dir: str | Path | None = None) -> House:
    """A `House` as given, or loaded by name once per process.

    Names: ``house-I``, ``house-II``, a scan id, ``procedural-<seed>`` (a generated house) or
    ``procedural-<seed>-<floors>x<rooms>x<viewpoints>`` (a generated house of that size).
    """
    if isinstance(house, House):
        return house
    key = (house, None if data_dir is None else str(data_dir))
    if key not in _HOUSES:
        match = _PROCEDURAL.match(house)
        if match:
            seed, floors, rooms, viewpoints = match.groups()
            sizes = {}
            if floors:
                sizes = dict(
                    n_floors=int(floors),
                    rooms_per_floor=int(rooms),
                    viewpoints_per_room=int(viewpoints),
                )
            _HOUSES[key] = generate_house(int(seed), name=house, **sizes)
        else:
            _HOUSES[key] = load_house(house, data_dir)
    return _HOUSES[key]


def resolve_start_pose(house: House, start: Any) -> int:
    """A pose integer from ``(viewpoint_id, heading_index, elevation_index)`` or an int."""
    if isinstance(start, int | np.integer):
        pose = int(start)
        if not 0 <= pose < house.n_poses:
            raise ConfigError(f"start pose {pose} is outside 0..{house.n_poses - 1}")
        return pose
    if not isinstance(start, Sequence) or len(start) != 3:
        raise ConfigError(f"start_pose must be (viewpoint_id, heading, elevation), got {start!r}")
    viewpoint, heading, elevation = start
    if not (0 <= int(heading) < N_HEADINGS and 0 <= int(elevation) < N_ELEVATIONS):
        raise ConfigError(f"heading must be 0..11 and elevation 0..2, got {heading}, {elevation}")
    try:
        v = house.viewpoint_index[str(viewpoint)]
    except KeyError:
        raise ConfigError(f"viewpoint {viewpoint!r} is not in {house.name}") from None
    return pose_index(v, int(heading), int(elevation))
