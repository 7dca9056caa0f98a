"""MatterSim's discrete-view navigation, precomputed as a transition table.

A pose is ``(viewpoint, heading_index 0..11, elevation_index 0..2)``, stored as one integer
``pose = 36 * viewpoint_index + 12 * elevation_index + heading_index`` so that the view part is
REVERIE's / R2R's view index. The five locomotive actions follow MatterSim exactly:

* ``left`` / ``right`` turn the heading by ∓30° (wrapping 0 ↔ 11);
* ``up`` / ``down`` change the elevation by ±30°, clamped at ±30° (a no-op at the limit);
* ``forward`` is MatterSim's ``populateNavigable``: the unobstructed neighbours whose horizontal
  direction is within half the horizontal field of view (``cos(angle) >= cos(vfov·W/H/2)``),
  sorted by ``sqrt(rel_heading² + rel_elevation²)``; the robot moves to the first one, keeping
  heading and elevation, and stays where there is none.

Because all of this is a pure function of the house, it is computed once into
``next_pose[pose, action]``; stepping one or a million robots is then a table look-up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.world.house import (
    IMAGE_HEIGHT_PX,
    IMAGE_WIDTH_PX,
    N_ELEVATIONS,
    N_HEADINGS,
    N_VIEWS,
    VFOV_DEG,
    House,
)

ACTION_NOISE = 0.1
"""probability that a locomotive action fails and the robot stays still (paper §3)"""
VIEW_STEP_DEG = 30
"""degrees between neighbouring headings, and between elevations (MatterSim's discrete views)"""
HEADING_STEP_RAD = math.radians(VIEW_STEP_DEG)
COS_HALF_HFOV = math.cos(math.radians(VFOV_DEG) * IMAGE_WIDTH_PX / IMAGE_HEIGHT_PX / 2)


class Move(IntEnum):
    """The five locomotive actions, in the order of the action space."""

    LEFT = 0
    RIGHT = 1
    UP = 2
    DOWN = 3
    FORWARD = 4


MOVE_NAMES: tuple[str, ...] = tuple(m.name.lower() for m in Move)
MOVE_INDEX: dict[str, int] = {name: i for i, name in enumerate(MOVE_NAMES)}
"""move name → action index (the operator's commands are names)"""
N_MOVES = len(Move)
DIALOG_ACTION = N_MOVES
"""the central action that starts a dialog (action 5, after the five moves)"""


def pose_index(viewpoint_index: int, heading_index: int, elevation_index: int) -> int:
    """The integer of a pose."""
    return viewpoint_index * N_VIEWS + elevation_index * N_HEADINGS + heading_index


def pose_parts(pose: int) -> tuple[int, int, int]:
    """(viewpoint_index, heading_index, elevation_index) of a pose integer."""
    viewpoint, view = divmod(int(pose), N_VIEWS)
    elevation, heading = divmod(view, N_HEADINGS)
    return viewpoint, heading, elevation


def heading_deg(heading_index: int) -> int:
    """Heading in degrees, clockwise from +y (what a person is told: ``heading 90°``)."""
    return VIEW_STEP_DEG * heading_index


def elevation_deg(elevation_index: int) -> int:
    """Elevation in degrees (index 1 = level, 0°)."""
    return VIEW_STEP_DEG * (elevation_index - 1)


def heading_rad(heading_index: int) -> float:
    """Heading in radians (0 = +y, clockwise)."""
    return heading_index * HEADING_STEP_RAD


def elevation_rad(elevation_index: int) -> float:
    """Elevation in radians (index 1 = level)."""
    return (elevation_index - 1) * HEADING_STEP_RAD


def navigable(
    house: House, viewpoint_index: int, heading_index: int, elevation_index: int
) -> list[int]:
    """MatterSim's ``navigableLocations`` minus the current viewpoint, best candidate first."""
    adjusted = math.pi / 2 - heading_rad(heading_index)
    cam_x, cam_y = math.cos(adjusted), math.sin(adjusted)
    elevation = elevation_rad(elevation_index)
    scored = []
    for j, tx, ty, pitch in neighbour_geometry(house, viewpoint_index):
        if tx * cam_x + ty * cam_y < COS_HALF_HFOV:
            continue
        rel_heading = math.atan2(tx * cam_y - ty * cam_x, tx * cam_x + ty * cam_y)
        rel_elevation = pitch - elevation
        scored.append((math.sqrt(rel_heading**2 + rel_elevation**2), j))
    scored.sort(key=lambda s: s[0])  # stable, like MatterSim's sort on distinct keys
    return [j for _, j in scored]


def neighbour_geometry(house: House, viewpoint_index: int) -> list[tuple[int, float, float, float]]:
    """``(j, tx, ty, pitch)`` of each unobstructed neighbour ``j`` at another horizontal place:
    the unit horizontal direction to it and the angle up to it (``atan2(dz, horizontal)``)."""
    vp = house.viewpoints[viewpoint_index]
    out = []
    for neighbor_id in vp.neighbors:
        j = house.viewpoint_index[neighbor_id]
        nx, ny, nz = house.viewpoints[j].position
        dx, dy, dz = nx - vp.position[0], ny - vp.position[1], nz - vp.position[2]
        horizontal = math.hypot(dx, dy)
        if horizontal == 0.0:
            continue
        out.append((j, dx / horizontal, dy / horizontal, math.atan2(dz, horizontal)))
    return out


@dataclass(frozen=True)
class TransitionTable:
    """``next_pose[pose, action]`` for every pose and locomotive action (noise-free)."""

    next_pose: NDArray[np.int32]
    """shape (n_poses, 5)"""

    @property
    def n_poses(self) -> int:
        """Number of poses."""
        return int(self.next_pose.shape[0])

    def next(self, pose: int, move: int) -> int:
        """The pose one noise-free move leads to from ``pose`` (``pose`` itself where the move
        has no effect): the one lookup of a move, for whoever steps one robot by hand."""
        return int(self.next_pose[pose, move])

    @property
    def flat(self) -> NDArray[np.int32]:
        """The table flattened to ``next_pose[5 * pose + action]`` (for batched gathers)."""
        return self.next_pose.reshape(-1)

    @cached_property
    def predecessors(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The reversed edges in CSR form, built once: ``(indptr, sources)``.

        The poses some action leads from into pose ``q`` are
        ``sources[indptr[q]:indptr[q + 1]]`` (with repeats when several actions do).
        """
        flat = self.flat
        order = np.argsort(flat, kind="stable")
        indptr = np.zeros(self.n_poses + 1, dtype=np.int64)
        np.cumsum(np.bincount(flat, minlength=self.n_poses), out=indptr[1:])
        return indptr, order // N_MOVES


def build_transitions(house: House) -> TransitionTable:
    """Compute the transition table of a house (MatterSim rules, no noise)."""
    pose = np.arange(house.n_poses, dtype=np.int32)
    viewpoint, view = np.divmod(pose, N_VIEWS)
    elevation, heading = np.divmod(view, N_HEADINGS)
    base = viewpoint * N_VIEWS
    table = np.empty((house.n_poses, N_MOVES), dtype=np.int32)
    table[:, Move.LEFT] = base + elevation * N_HEADINGS + (heading - 1) % N_HEADINGS
    table[:, Move.RIGHT] = base + elevation * N_HEADINGS + (heading + 1) % N_HEADINGS
    table[:, Move.UP] = base + np.minimum(elevation + 1, N_ELEVATIONS - 1) * N_HEADINGS + heading
    table[:, Move.DOWN] = base + np.maximum(elevation - 1, 0) * N_HEADINGS + heading
    forward = pose.copy()  # no candidate: forward is a no-op
    for v in range(house.n_viewpoints):
        for e, row in enumerate(_forward_candidates(house, v)):
            for h, j in enumerate(row):
                if j is not None:
                    forward[pose_index(v, h, e)] = pose_index(j, h, e)
    table[:, Move.FORWARD] = forward
    table.setflags(write=False)
    return TransitionTable(table)


def _forward_candidates(house: House, viewpoint_index: int) -> list[list[int | None]]:
    """``[elevation][heading]`` → the first of `navigable`'s candidates (None if none).

    The same arithmetic as `navigable`, in the same order (so the same floats), but the
    neighbour geometry is computed once per viewpoint and the field-of-view test and
    relative heading once per heading, instead of once per pose.
    """
    geometry = neighbour_geometry(house, viewpoint_index)
    best: list[list[int | None]] = [[None] * N_HEADINGS for _ in range(N_ELEVATIONS)]
    for h in range(N_HEADINGS):
        adjusted = math.pi / 2 - heading_rad(h)
        cam_x, cam_y = math.cos(adjusted), math.sin(adjusted)
        in_view = [
            (j, math.atan2(tx * cam_y - ty * cam_x, tx * cam_x + ty * cam_y), pitch)
            for j, tx, ty, pitch in geometry
            if tx * cam_x + ty * cam_y >= COS_HALF_HFOV
        ]
        if not in_view:
            continue
        for e in range(N_ELEVATIONS):
            elevation = elevation_rad(e)
            scored = [
                (math.sqrt(rel_heading**2 + (pitch - elevation) ** 2), j)
                for j, rel_heading, pitch in in_view
            ]
            best[e][h] = min(scored, key=lambda s: s[0])[1]  # first of equals, as sort is stable
    return best


def transitions(house: House) -> TransitionTable:
    """The house's transition table, built once and cached on the house."""
    if "transitions" not in house.cache:
        house.cache["transitions"] = build_transitions(house)
    return house.cache["transitions"]


def draw_noise(
    rngs: Sequence[np.random.Generator], per_stream: int, noise: float = ACTION_NOISE
) -> NDArray[np.bool_] | None:
    """Which robots' actions succeed this step (None: all, noise off).

    The one draw of the action noise (docs/design.md §2, §14): robots ``[s·n, (s+1)·n)`` draw
    one float32 uniform each from stream ``s``'s generator, moving or not, so a stream does not
    depend on who moved or on the other streams. One robot of one stream is the single env.
    """
    if noise <= 0.0:
        return None
    if len(rngs) == 1:
        return rngs[0].random(per_stream, dtype=np.float32) >= noise
    return np.concatenate([rng.random(per_stream, dtype=np.float32) for rng in rngs]) >= noise


class Float32Uniforms:
    """A generator's float32 uniforms for one robot, drawn in blocks but handed out, and left
    in the generator, exactly as one ``rng.random(dtype=np.float32)`` call each would.

    One call per step costs a microsecond, a block's element a tenth of it. Before anything else
    draws from ``rng``, `sync` puts the generator where the single draws would have left it
    (it replays the used part of the block), so the stream is the batched simulator's.
    """

    BLOCK = 256

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._block: list[float] = []
        self._used = 0
        self._state: dict[str, Any] | None = None
        self._noise, self._threshold = 0.0, 0.0

    def next(self) -> float:
        """The next uniform (an exact float32 value, as a Python float)."""
        if self._used == len(self._block):
            self._state = self.rng.bit_generator.state
            self._block = self.rng.random(self.BLOCK, dtype=np.float32).tolist()
            self._used = 0
        u = self._block[self._used]
        self._used += 1
        return u

    def fails(self, noise: float) -> bool:
        """Whether the next uniform makes an action fail: below ``noise`` rounded to float32
        (numpy compares a float32 array with a Python float in float32)."""
        if noise != self._noise:
            self._noise, self._threshold = noise, float(np.float32(noise))
        return self.next() < self._threshold

    def sync(self) -> None:
        """Leave the generator as if only the uniforms handed out had been drawn."""
        if self._state is not None and self._used < len(self._block):
            self.rng.bit_generator.state = self._state
            if self._used:
                self.rng.random(self._used, dtype=np.float32)
        self._block, self._used, self._state = [], 0, None


def move_poses(
    table: TransitionTable | NDArray[np.integer],
    poses: NDArray[np.integer],
    actions: NDArray[np.integer],
    ok: NDArray[np.bool_] | None,
    moving: NDArray[np.bool_] | None = None,
) -> NDArray[np.integer]:
    """Step a batch of robots whose actions succeed where ``ok`` (None: all succeed).

    ``table`` is a `TransitionTable` or its flat ``next_pose[5 * pose + action]`` array.
    Robots whose ``moving`` entry is False stay where they are (a dialog step); their
    ``actions`` entry may be anything (the dialog action reads the table at ``forward``).
    """
    flat = table.flat if isinstance(table, TransitionTable) else table
    moved = flat[poses * N_MOVES + np.minimum(actions, N_MOVES - 1)]
    go = moving
    if ok is not None:
        go = ok if go is None else go & ok
    return moved if go is None else np.where(go, moved, poses)


def step_poses(
    table: TransitionTable | NDArray[np.integer],
    poses: NDArray[np.integer] | int,
    actions: NDArray[np.integer] | int,
    rngs: np.random.Generator | Float32Uniforms | Sequence[np.random.Generator],
    noise: float = ACTION_NOISE,
    moving: NDArray[np.bool_] | bool | None = None,
) -> Any:
    """One step of robots, noise and move: each action fails (the robot stays) with
    probability ``noise``, drawn by `draw_noise` (``rngs``: one generator, or one per stream
    of equally many robots); the move is `move_poses`. The batched simulator, the single env
    and the web episode all step through this function.

    ``poses`` and ``actions`` may be plain ints (one robot, one generator or its
    `Float32Uniforms`): the same draw (a float32 uniform is one of `draw_noise`'s, compared
    with ``noise`` in float32 as numpy compares them) and the same move in Python numbers, for
    the single env."""
    if isinstance(poses, int):
        if noise > 0.0:  # drawn first: a robot that does not move draws too
            if type(rngs) is Float32Uniforms:
                if rngs.fails(noise):
                    return poses
            elif not isinstance(rngs, np.random.Generator):
                raise TypeError("one robot draws its noise from one generator")
            elif float(rngs.random(dtype=np.float32)) < float(np.float32(noise)):
                return poses
        if moving is not None and not moving:
            return poses
        flat = table.flat if type(table) is TransitionTable else table
        return int(flat[poses * N_MOVES + (actions if actions < N_MOVES else N_MOVES - 1)])
    rngs = [rngs] if isinstance(rngs, np.random.Generator) else list(rngs)
    ok = draw_noise(rngs, poses.shape[0] // len(rngs), noise)
    return move_poses(table, poses, actions, ok, moving)
