"""Fixtures of the dialog tests (``door_house`` lives in tests/conftest.py)."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from gvdn.world.house import House
from gvdn.world.navigation import N_MOVES, transitions
from gvdn.world.task import Target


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
