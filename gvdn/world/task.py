"""Targets, target poses and start poses: the GVDN task as pure functions of a house.

Target rule (docs/design.md §3, deterministic from the data): among the *single-instance* categories,
keep those whose target poses can be reached within ``max_start_distance`` (15) actions from
at least ``min_reachable_fraction`` (10 %) of the house's poses; rank them by the number of
views whose box contains the image centre (320, 240), ties by largest single box area, then by
name; take the first ``n_targets`` (4). A target's poses are the views whose box contains the
image centre (if none, its largest-box view): arriving there is "standing in front of and
facing the target". Start poses are the poses 1..15 optimal actions away, never at a viewpoint
without neighbours.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError
from gvdn.world.house import IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, N_VIEWS, House, HouseObject
from gvdn.world.navigation import transitions
from gvdn.world.paths import distances_to

IMAGE_CENTRE_PX = (IMAGE_WIDTH_PX // 2, IMAGE_HEIGHT_PX // 2)
MAX_START_DISTANCE = 15
"""start poses at most this many optimal actions from the target ("no more than 15 steps", §3)"""
MAX_STEPS = 50
"""central steps per episode before truncation ("in < 50 steps", paper §3)"""
MIN_REACHABLE_FRACTION = 0.10
N_TARGETS = 4


@dataclass(frozen=True, eq=False)
class Target:
    """One target object with its target poses and every pose's distance to them.

    Compared and hashed by identity (``eq=False``): the generated ``==`` would compare the
    arrays and raise, breaking ``targets.index(t)`` and ``t in targets``.
    """

    category: str
    object_id: int
    poses: NDArray[np.int32]
    """target pose integers"""
    distance: NDArray[np.int16]
    """fewest noise-free actions from each pose to a target pose"""
    start_poses: NDArray[np.int32]
    """poses 1..max_start_distance actions away, at viewpoints with neighbours"""
    centred_views: int
    """views whose box contains the image centre (the ranking key)"""

    @property
    def mean_optimal_distance(self) -> float:
        """Mean optimal distance over the start poses (uniform start sampling)."""
        if self.start_poses.size == 0:
            return float("nan")
        return float(self.distance[self.start_poses].mean())


def draw_start(target: Target, rng: np.random.Generator, house: str) -> int:
    """A start pose drawn uniformly among ``target``'s (docs/design.md §3) with one
    ``rng.integers`` call: the start of `draw_fixed_episodes`, and of a fixed episode whose
    target is given."""
    if target.start_poses.size == 0:
        raise ConfigError(f"target {target.category!r} has no start pose in {house}")
    return int(target.start_poses[int(rng.integers(target.start_poses.size))])


def draw_fixed_episodes(
    targets: Sequence[Sequence[Target]],
    house_names: Sequence[str],
    rng: np.random.Generator,
    n: int,
) -> list[tuple[int, int, int]]:
    """The one draw of fixed episodes (docs/design.md §11): ``n`` (house, target, start pose)
    triples, local indices, from ``rng``: a uniform house when there are several, a uniform
    one of its ``targets``, then a uniform start pose among the target's (`draw_start`).

    Every fixed episode comes from here: a run's evaluation set and the benchmark's episode
    files (`gvdn.experiments.evaluation.evaluation_set`), the dialogs played away from
    navigation, and, as a set of one (`draw_fixed_episode`), the web page's episode,
    `gvdn/Dialog-v0`, ``gvdn dialog`` and ``gvdn demo``. Training episodes, drawn for every
    robot at once, are `gvdn.envs.rules.EpisodeRules.draw_episodes`; the two differ in how
    numbers come off the generator, and every published number rests on both (design.md
    says what making them one would cost)."""
    if len(targets) == 1:  # one call for the whole set
        picked = [(0, int(t)) for t in rng.integers(len(targets[0]), size=n)]
    else:
        picked = []
        for _ in range(n):
            h = int(rng.integers(len(targets)))
            picked.append((h, int(rng.integers(len(targets[h])))))
    return [(h, t, draw_start(targets[h][t], rng, house_names[h])) for h, t in picked]


def draw_fixed_episode(
    targets: Sequence[Target],
    house: str,
    rng: np.random.Generator,
    target: Target | None = None,
    start: int | None = None,
) -> tuple[Target, int]:
    """One fixed episode of one house, what is not given drawn as `draw_fixed_episodes` draws
    a set of one (a target by one ``rng.integers``, then its start pose; the same numbers,
    tests/world/test_fixed_episodes.py): the web page's, `gvdn/Dialog-v0`'s, ``gvdn dialog``'s
    and ``gvdn demo``'s episode, whose target or start pose a user may name."""
    if target is None:
        target = targets[int(rng.integers(len(targets)))]
    return target, draw_start(target, rng, house) if start is None else start


def box_contains_centre(box: Sequence[int]) -> bool:
    """Whether a box ``(x, y, w, h)`` contains the image centre (edges inclusive)."""
    x, y, w, h = box
    cx, cy = IMAGE_CENTRE_PX
    return x <= cx <= x + w and y <= cy <= y + h


def target_poses(house: House, obj: HouseObject) -> NDArray[np.int32]:
    """The poses facing an object: views whose box holds the image centre, else its largest."""
    centred, largest, largest_area = [], None, -1
    for vp_id, views in obj.views.items():
        v = house.viewpoint_index[vp_id]
        for view, box in zip(views.view_indices, views.boxes, strict=True):
            pose = v * N_VIEWS + view
            if box_contains_centre(box):
                centred.append(pose)
            if box[2] * box[3] > largest_area:
                largest, largest_area = pose, box[2] * box[3]
    poses = centred or ([largest] if largest is not None else [])
    return np.array(sorted(poses), dtype=np.int32)


def _start_poses(house: House, distance: NDArray[np.int16], max_distance: int) -> NDArray[np.int32]:
    connected = np.repeat([len(vp.neighbors) > 0 for vp in house.viewpoints], N_VIEWS)
    ok = (distance >= 1) & (distance <= max_distance) & connected
    return np.flatnonzero(ok).astype(np.int32)


def make_target(house: House, category: str, max_distance: int = MAX_START_DISTANCE) -> Target:
    """The target for one single-instance category."""
    ids = house.categories.get(category)
    if not ids:
        raise ConfigError(f"{house.name} has no object of category {category!r}")
    if len(ids) != 1:
        raise ConfigError(f"category {category!r} has {len(ids)} objects in {house.name}; need 1")
    obj = house.objects[ids[0]]
    poses = target_poses(house, obj)
    if poses.size == 0:
        raise ConfigError(f"{category!r} is never seen in {house.name}: no target pose")
    distance = distances_to(transitions(house), poses)
    centred = sum(box_contains_centre(b) for vw in obj.views.values() for b in vw.boxes)
    return Target(
        category, obj.id, poses, distance, _start_poses(house, distance, max_distance), centred
    )


def ranked_categories(house: House) -> list[str]:
    """The single-instance categories that have a view, in the rule's order: most views whose
    box holds the image centre, then largest single box, then name."""
    ranked = []
    for category, ids in house.categories.items():
        obj = house.objects[ids[0]]
        if len(ids) == 1 and obj.views:
            centred = sum(box_contains_centre(b) for vw in obj.views.values() for b in vw.boxes)
            largest = max(vw.largest_area() for vw in obj.views.values())
            ranked.append((-centred, -largest, category))
    return [category for _, _, category in sorted(ranked)]


def candidate_targets(house: House, max_distance: int = MAX_START_DISTANCE) -> list[Target]:
    """Every single-instance category that has at least one target pose, ranked by the rule."""
    return [make_target(house, c, max_distance) for c in ranked_categories(house)]


def choose_targets(
    house: House,
    n_targets: int = N_TARGETS,
    max_distance: int = MAX_START_DISTANCE,
    min_reachable_fraction: float = MIN_REACHABLE_FRACTION,
    categories: Sequence[str] | None = None,
) -> list[Target]:
    """The house's targets: the given categories, or the default rule's top ``n_targets``.

    The rule walks the ranking and stops at the ``n_targets``-th category that passes the
    reachability clause, so a large scan does not compute distances for all its categories.

    Raises:
        ConfigError: no category satisfies the rule; the one-line message says why.
    """
    key = ("targets", n_targets, max_distance, min_reachable_fraction, tuple(categories or ()))
    if key in house.cache:
        return house.cache[key]
    if categories:
        chosen = [make_target(house, c, max_distance) for c in categories]
    else:
        enough = min_reachable_fraction * house.n_poses
        ranked = ranked_categories(house)
        chosen, best = [], (0, "")
        for category in ranked:
            target = make_target(house, category, max_distance)
            best = max(best, (target.start_poses.size, category))
            if target.start_poses.size >= enough:
                chosen.append(target)
                if len(chosen) == n_targets:
                    break
        if not chosen:
            raise ConfigError(_no_target_reason(house, ranked, best, max_distance, enough))
    house.cache[key] = chosen
    return chosen


def _no_target_reason(
    house: House, ranked: list[str], best: tuple[int, str], max_distance: int, enough: float
) -> str:
    """One line: why the target rule finds nothing in this house, and what to do instead."""
    where = f"{house.name}: no object satisfies the target rule (docs/design.md §3)"
    fix = "give the target categories explicitly (task.targets)"
    if not ranked:
        return f"{where}: no single-instance category has a REVERIE view; {fix}"
    share = best[0] / house.n_poses
    return (
        f"{where}: none of its {len(ranked)} single-instance categories with a view is within "
        f"{max_distance} actions of {enough / house.n_poses:.0%} of the poses (best: "
        f"{best[1]!r}, {share:.1%}); {fix}"
    )


def graph_diameter(house: House) -> int:
    """Largest shortest-path length in hops over connected viewpoint pairs."""
    import networkx as nx  # deferred: 0.2 s to load, and only the statistics need it (not the parser)

    graph = nx.Graph()
    graph.add_nodes_from(vp.id for vp in house.viewpoints)
    graph.add_edges_from((vp.id, n) for vp in house.viewpoints for n in vp.neighbors)
    return max(
        max(nx.single_source_shortest_path_length(graph, vp.id).values()) for vp in house.viewpoints
    )
