"""Shortest action distances and paths to a set of target poses (noise-free dynamics)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gvdn.world.navigation import N_MOVES, TransitionTable

UNREACHABLE = np.iinfo(np.int16).max
"""distance of a pose from which the target set cannot be reached"""


def distances_to(table: TransitionTable, targets: NDArray[np.integer]) -> NDArray[np.int16]:
    """Fewest actions from every pose to any pose of ``targets`` (``UNREACHABLE`` if none).

    Breadth-first search backwards from the target set over the table's reversed edges
    (`TransitionTable.predecessors`): one array step per distance level, so a 300-viewpoint
    scan costs as many steps as its longest shortest path, each touching only the new level.
    """
    indptr, sources = table.predecessors
    dist = np.full(table.n_poses, UNREACHABLE, dtype=np.int16)
    frontier = np.unique(np.asarray(targets, dtype=np.int64))
    dist[frontier] = 0
    level = 0
    while frontier.size:
        level += 1
        starts = indptr[frontier]
        counts = indptr[frontier + 1] - starts
        total = int(counts.sum())
        if total == 0:
            break
        first = np.cumsum(counts) - counts  # where each pose's predecessors start in `found`
        found = sources[np.repeat(starts - first, counts) + np.arange(total)]
        found = np.unique(found[dist[found] == UNREACHABLE])
        dist[found] = level
        frontier = found
    return dist


def optimal_actions(table: TransitionTable, dist: NDArray[np.int16]) -> NDArray[np.int8]:
    """For every pose, the lowest-numbered action that reduces the distance by one (−1 if none)."""
    after = dist[table.next_pose].astype(np.int32)
    good = after == dist.astype(np.int32)[:, None] - 1
    best = np.argmax(good, axis=1).astype(np.int8)
    best[~good.any(axis=1)] = -1
    return best


def shortest_path(
    table: TransitionTable, dist: NDArray[np.int16], start: int, max_len: int | None = None
) -> list[int]:
    """Actions of one shortest path from ``start`` to the target set (empty if unreachable)."""
    if dist[start] >= UNREACHABLE:
        return []
    actions: list[int] = []
    pose = int(start)
    limit = int(dist[start]) if max_len is None else min(int(dist[start]), max_len)
    while len(actions) < limit:
        for a in range(N_MOVES):
            nxt = int(table.next_pose[pose, a])
            if dist[nxt] == dist[pose] - 1:
                actions.append(a)
                pose = nxt
                break
    return actions
