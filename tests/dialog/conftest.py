"""Fixtures of the dialog tests: a two-room procedural house built for hand-worked cases.

``door_house``: a kitchen (room 0: vp0 at x=1, vp1 at x=3) and a living room (room 1: vp2 at
x=5.5, vp3 at x=7.5, vp4 at (6.5, 1.0)), joined by a door, all at y=2.5 except vp4, in a
chain vp0–vp1–vp2 and a triangle vp2–vp3–vp4. Objects:

* ``sink`` in the kitchen near vp0 — only the kitchen holds one;
* ``lamp`` in the living room just past the door (x=4.6): seen from both kitchen viewpoints
  through the door, but largest from vp2, so its room is the living room;
* ``clock`` at the living room's far wall (x=8.5): the single-instance target, faced from vp2
  and vp3 at heading 3 (90°, +x);
* a ``chair`` in each room: informing it narrows nothing.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from gvdn.world.house import House
from gvdn.world.navigation import N_MOVES, transitions
from gvdn.world.procedural import PlacedObject, build_house
from gvdn.world.task import Target

Z = 1.5


@pytest.fixture(scope="session")
def door_house() -> House:
    """The two-room house of the module docstring."""
    positions = [(1.0, 2.5, Z), (3.0, 2.5, Z), (5.5, 2.5, Z), (7.5, 2.5, Z), (6.5, 1.0, Z)]
    objects = [
        PlacedObject("sink", 0, (0.3, 2.5, 1.0), 0.3),
        PlacedObject("lamp", 1, (4.6, 2.5, 1.5), 0.3),
        PlacedObject("clock", 1, (8.5, 2.5, 1.5), 0.3),
        PlacedObject("chair", 0, (2.0, 4.0, 0.5), 0.4),
        PlacedObject("chair", 1, (6.5, 4.0, 0.5), 0.4),
    ]
    return build_house(
        "door-test",
        positions,
        [0, 0, 1, 1, 1],
        [(0, 1), (1, 2), (2, 3), (2, 4), (3, 4)],
        ["kitchen", "living room"],
        objects,
        {(0, 1), (1, 0)},
    )


@pytest.fixture(scope="session")
def bfs_path() -> Callable[[House, Target, int, int], list[int]]:
    """An independent planner: breadth-first distances to the target poses over the
    transition table, then greedily the lowest-numbered action that gets one closer."""

    def plan(house: House, target: Target, start: int, limit: int = 3) -> list[int]:
        table = transitions(house).next_pose
        n = table.shape[0]
        preds: list[list[int]] = [[] for _ in range(n)]
        for p in range(n):
            for a in range(N_MOVES):
                preds[int(table[p, a])].append(p)
        dist = {int(p): 0 for p in target.poses}
        frontier = list(dist)
        while frontier:
            nxt = []
            for q in frontier:
                for p in preds[q]:
                    if p not in dist:
                        dist[p] = dist[q] + 1
                        nxt.append(p)
            frontier = nxt
        if start not in dist:
            return []
        path, pose = [], start
        while dist[pose] > 0 and len(path) < limit:
            a = next(
                a for a in range(N_MOVES) if dist.get(int(table[pose, a]), -9) == dist[pose] - 1
            )
            path.append(a)
            pose = int(table[pose, a])
        return path

    return plan
