"""SPL, navigation error, oracle success and path length, computed by hand on a house whose
geometry is known (door_house: viewpoints on a line at x = 1, 3, 5.5, 7.5 and one at
(6.5, 1.0); the clock is faced from vp2 and vp3)."""

from __future__ import annotations

import math

import pytest

from gvdn.experiments.metrics import navigation_metrics
from gvdn.world.geodesic import geodesic_m
from gvdn.world.house import House
from gvdn.world.task import make_target

DIAGONAL = math.hypot(1.0, 1.5)
"""vp2 (5.5, 2.5) ↔ vp4 (6.5, 1.0) and vp4 ↔ vp3 (7.5, 2.5)"""


@pytest.fixture(scope="module")
def clock(door_house: House) -> object:
    return make_target(door_house, "clock")


def test_the_graph_distances_are_metres_along_edges(door_house: House) -> None:
    d = geodesic_m(door_house)
    assert d[0, 1] == pytest.approx(2.0) and d[0, 2] == pytest.approx(4.5)
    assert d[2, 3] == pytest.approx(2.0)  # the direct edge, not the detour through vp4
    assert d[1, 4] == pytest.approx(2.5 + DIAGONAL)


@pytest.mark.parametrize(
    ("path", "success", "spl", "length", "error", "oracle"),
    [
        ([0, 1, 2], True, 1.0, 4.5, 0.0, True),  # the shortest path
        ([0, 1, 0, 1, 2], True, 4.5 / 8.5, 8.5, 0.0, True),  # a detour back and forth
        ([0, 0, 1, 1, 2], True, 1.0, 4.5, 0.0, True),  # turns in place cost no metres
        ([1, 2, 4, 3], True, 2.5 / (2.5 + 2 * DIAGONAL), 2.5 + 2 * DIAGONAL, 0.0, True),
        ([0, 1], False, 0.0, 2.0, 2.5, False),  # stopped short
        ([0, 1, 2, 1], False, 0.0, 7.0, 2.5, True),  # passed the target: oracle success only
    ],
)
def test_metrics_by_hand(door_house: House, clock: object, path: list[int], success: bool,
                         spl: float, length: float, error: float, oracle: bool) -> None:  # fmt: skip
    m = navigation_metrics(door_house, clock, path, success)
    assert m["spl"] == pytest.approx(spl)
    assert m["path_length_m"] == pytest.approx(length)
    assert m["navigation_error_m"] == pytest.approx(error)
    assert m["oracle_success"] is oracle
    assert 0.0 <= m["spl"] <= float(success)  # SPL never exceeds success (R2R's invariant)


def test_a_start_at_a_target_viewpoint_needs_no_metres(door_house: House, clock: object) -> None:
    assert navigation_metrics(door_house, clock, [2], True)["spl"] == 1.0
    assert navigation_metrics(door_house, clock, [2], False)["spl"] == 0.0
    assert navigation_metrics(door_house, clock, [2], True)["shortest_path_m"] == 0.0


def test_the_batched_metrics_are_the_single_episode_ones(door_house: House, clock: object) -> None:
    import numpy as np

    from gvdn.experiments.metrics import batch_navigation_metrics

    rng = np.random.default_rng(0)
    graph = {v: [door_house.viewpoint_index[u] for u in vp.neighbors] for v, vp in enumerate(door_house.viewpoints)}
    paths, lengths, success = np.full((200, 12), -1), np.zeros(200, dtype=int), rng.random(200) < 0.5
    for i in range(200):
        walk = [int(rng.integers(door_house.n_viewpoints))]
        for _ in range(int(rng.integers(0, 11))):
            walk.append(int(rng.choice(graph[walk[-1]])))
        walk = [v for j, v in enumerate(walk) if j == 0 or v != walk[j - 1]]
        paths[i, : len(walk)], lengths[i] = walk, len(walk)
    batch = batch_navigation_metrics(door_house, clock, paths, lengths, success)
    for i in range(200):
        one = navigation_metrics(door_house, clock, paths[i, : lengths[i]].tolist(), bool(success[i]))
        for k, v in one.items():
            assert batch[k][i] == pytest.approx(v), (i, k)


def test_an_evaluation_reports_the_metrics_of_every_episode(data_dir: object) -> None:
    from gvdn.experiments.config import build_config
    from gvdn.experiments.training import GroupTrainer

    trainer = GroupTrainer([build_config(method="nav-rbd-dqn", house="house-I", eval_episodes=40,
                                         data_dir=str(data_dir))])  # fmt: skip
    result = trainer.evaluate()
    nav = result.navigation
    assert len(result.paths) == 40 and all(len(p) >= 1 for p in result.paths)
    assert (nav["spl"] <= result.success).all() and (nav["spl"] >= 0).all()
    assert (nav["navigation_error_m"][result.success] == 0).all()  # arrived: at a target viewpoint
    assert nav["oracle_success"][result.success].all()
    assert (nav["shortest_path_m"] >= 0).all() and (nav["path_length_m"] >= 0).all()
    row = trainer.record_evaluation()[0]
    assert row["spl"] == round(float(nav["spl"].mean()), 6)
    assert row["oracle_success"] == round(float(nav["oracle_success"].mean()), 6)
