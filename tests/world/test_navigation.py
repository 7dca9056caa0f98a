"""Navigation rules (docs/design.md §2) on the real houses and on procedural ones, and the MatterSim oracle.

Each rule is checked exhaustively over every pose of a house by an ``assert_*`` helper; the
helpers run on house-I, house-II, fixed procedural houses, and (hypothesis) on procedural
houses of random shapes. Forward is checked against an independent angle-based
re-derivation of MatterSim's rule, and house-I against the real simulator's recorded table.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections import deque
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gvdn.envs import NavigationEnv
from gvdn.world import generate_house
from gvdn.world.house import N_ELEVATIONS, N_HEADINGS, N_VIEWS, House
from gvdn.world.navigation import (
    COS_HALF_HFOV,
    MOVE_NAMES,
    N_MOVES,
    Move,
    navigable,
    pose_index,
    pose_parts,
    step_poses,
    transitions,
)
from gvdn.world.paths import UNREACHABLE, distances_to, optimal_actions, shortest_path
from gvdn.world.task import choose_targets

from ..conftest import DATA_DIR, MATTERSIM_ORACLE

ORACLE = MATTERSIM_ORACLE
HOUSE_I_SCAN = "8194nk5LbLH"
ISOLATED_VIEWPOINT = "2ade9ff61be94782b425dd9f04d7847d"
"""house-II's viewpoint without any unobstructed neighbour"""
HALF_HFOV = math.radians(60.0) * 640 / 480 / 2
"""MatterSim's half horizontal field of view (40°) for 640×480 at vfov 60°"""
HOUSES = ("house-I", "house-II", "procedural-0", "procedural-5")
L, R, U, D, F = Move.LEFT, Move.RIGHT, Move.UP, Move.DOWN, Move.FORWARD


@pytest.fixture(scope="module", params=HOUSES)
def house(request: pytest.FixtureRequest) -> House:
    """Each house of `HOUSES`: the two real ones and two procedural ones."""
    if request.param.startswith("procedural-"):
        return generate_house(int(request.param.removeprefix("procedural-")))
    return request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[request.param])


def pose_grid(house: House) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(poses, viewpoint, heading, elevation) arrays over every pose."""
    poses = np.arange(house.n_poses)
    viewpoint, view = np.divmod(poses, N_VIEWS)
    elevation, heading = np.divmod(view, N_HEADINGS)
    return poses, viewpoint, heading, elevation


# -- independent re-derivation of the forward rule (angles, not dot products) -------------------


def in_view_keys(house: House, v: int, heading: int, elevation: int) -> dict[int, float]:
    """Neighbours within ±40° of the camera heading → sqrt(rel_heading² + rel_elevation²)."""
    here = house.viewpoints[v].position
    keys = {}
    for nid in house.viewpoints[v].neighbors:
        j = house.viewpoint_index[nid]
        dx, dy, dz = (b - a for a, b in zip(here, house.viewpoints[j].position, strict=True))
        bearing = math.atan2(dx, dy)  # 0 = +y, clockwise: the heading convention
        rel_heading = (bearing - heading * math.pi / 6 + math.pi) % (2 * math.pi) - math.pi
        if abs(rel_heading) <= HALF_HFOV:
            rel_elevation = math.atan2(dz, math.hypot(dx, dy)) - (elevation - 1) * math.pi / 6
            keys[j] = math.hypot(rel_heading, rel_elevation)
    return keys


# -- the rules, each over every pose of a house -------------------------------------------------


def assert_turns(house: House) -> None:
    """left/right turn ∓30° with wrap-around, keep viewpoint and elevation, undo each other."""
    nxt = transitions(house).next_pose
    poses, v, h, e = pose_grid(house)
    np.testing.assert_array_equal(nxt[nxt[:, L], R], poses)
    np.testing.assert_array_equal(nxt[nxt[:, R], L], poses)
    np.testing.assert_array_equal(nxt[:, L], v * N_VIEWS + e * N_HEADINGS + (h - 1) % N_HEADINGS)
    np.testing.assert_array_equal(nxt[:, R], v * N_VIEWS + e * N_HEADINGS + (h + 1) % N_HEADINGS)


def assert_elevation(house: House) -> None:
    """up/down change elevation by ±30° and are no-ops at +30° / −30° (clamped)."""
    nxt = transitions(house).next_pose
    poses, v, h, e = pose_grid(house)
    top, bottom = e == N_ELEVATIONS - 1, e == 0
    np.testing.assert_array_equal(nxt[top, U], poses[top])
    np.testing.assert_array_equal(nxt[bottom, D], poses[bottom])
    np.testing.assert_array_equal(nxt[~top, U], poses[~top] + N_HEADINGS)
    np.testing.assert_array_equal(nxt[~bottom, D], poses[~bottom] - N_HEADINGS)
    up3, down3 = nxt[nxt[nxt[:, U], U], U], nxt[nxt[nxt[:, D], D], D]
    np.testing.assert_array_equal(up3, v * N_VIEWS + 2 * N_HEADINGS + h)
    np.testing.assert_array_equal(down3, v * N_VIEWS + h)


def assert_forward(house: House) -> None:
    """forward: the best in-view neighbour (same view index), or a no-op when none is in view."""
    nxt = transitions(house).next_pose
    for pose in range(house.n_poses):
        v, h, e = pose_parts(pose)
        keys = in_view_keys(house, v, h, e)
        target_v, target_view = divmod(int(nxt[pose, F]), N_VIEWS)
        assert target_view == pose % N_VIEWS, f"forward changed the view at pose {pose}"
        assert navigable(house, v, h, e) == sorted(keys, key=keys.__getitem__)
        if not keys:
            assert target_v == v, f"forward moved from pose {pose} with no neighbour in view"
            continue
        assert house.viewpoints[target_v].id in house.viewpoints[v].neighbors
        assert keys[target_v] == min(keys.values()), f"forward at pose {pose} skipped a closer one"


def assert_rules(house: House) -> None:
    """Every navigation rule of docs/design.md §2."""
    table = transitions(house)
    assert table.next_pose.shape == (house.n_poses, N_MOVES)
    assert table.next_pose.dtype == np.int32
    assert not table.next_pose.flags.writeable
    assert table.next_pose.min() >= 0 and table.next_pose.max() < house.n_poses
    assert_turns(house)
    assert_elevation(house)
    assert_forward(house)


# -- the rules on fixed houses ------------------------------------------------------------------


def test_turns_are_inverse_and_wrap(house: House) -> None:
    assert_turns(house)


def test_elevation_is_clamped(house: House) -> None:
    assert_elevation(house)


def test_forward_follows_populate_navigable(house: House) -> None:
    assert_forward(house)


def test_table_is_int32_read_only_and_cached(house: House) -> None:
    assert_rules(house)
    assert transitions(house) is transitions(house)


def test_forward_is_a_no_op_at_some_poses_and_moves_at_others(house: House) -> None:
    """Both branches of the forward rule are exercised in every house."""
    nxt = transitions(house).next_pose
    stays = nxt[:, F] == np.arange(house.n_poses)
    assert stays.any() and not stays.all()


@given(
    seed=st.integers(0, 10_000),
    n_floors=st.integers(1, 3),
    rooms_per_floor=st.integers(1, 4),
    viewpoints_per_room=st.integers(1, 4),
)
@settings(max_examples=15, deadline=None)
def test_rules_hold_on_random_procedural_houses(
    seed: int, n_floors: int, rooms_per_floor: int, viewpoints_per_room: int
) -> None:
    house = generate_house(
        seed,
        n_floors=n_floors,
        rooms_per_floor=rooms_per_floor,
        viewpoints_per_room=viewpoints_per_room,
    )
    assert_rules(house)


@given(
    v=st.integers(0, 10_000),
    heading=st.integers(0, N_HEADINGS - 1),
    elevation=st.integers(0, N_ELEVATIONS - 1),
)
def test_pose_index_round_trips_and_view_is_r2r_numbering(
    v: int, heading: int, elevation: int
) -> None:
    pose = pose_index(v, heading, elevation)
    assert pose_parts(pose) == (v, heading, elevation)
    assert pose % N_VIEWS == 12 * elevation + heading


def test_move_names_are_the_action_order() -> None:
    assert MOVE_NAMES == ("left", "right", "up", "down", "forward")
    assert N_MOVES == 5
    assert [int(m) for m in Move] == [0, 1, 2, 3, 4]


# -- edges: forward only along unobstructed edges of the connectivity file ----------------------


@pytest.mark.parametrize("name", ["house-I", "house-II"])
def test_forward_moves_only_along_unobstructed_connectivity_edges(
    name: str, request: pytest.FixtureRequest
) -> None:
    house = request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[name])
    records = json.loads(
        (DATA_DIR / "connectivity" / f"{house.scan}_connectivity.json").read_text()
    )
    row = {rec["image_id"]: i for i, rec in enumerate(records)}
    nxt = transitions(house).next_pose
    moved = 0
    for pose in range(house.n_poses):
        a, b = house.viewpoints[pose // N_VIEWS].id, house.viewpoints[nxt[pose, F] // N_VIEWS].id
        if a != b:
            moved += 1
            assert records[row[a]]["unobstructed"][row[b]] and records[row[b]]["included"]
    assert moved > 0


def test_isolated_viewpoint_of_house_ii_cannot_be_left(house_ii: House) -> None:
    """The viewpoint without neighbours: forward is a no-op in all 36 views, no action leaves."""
    v = house_ii.viewpoint_index[ISOLATED_VIEWPOINT]
    assert house_ii.viewpoints[v].neighbors == ()
    nxt = transitions(house_ii).next_pose
    poses = np.arange(v * N_VIEWS, (v + 1) * N_VIEWS)
    np.testing.assert_array_equal(nxt[poses, F], poses)
    assert (nxt[poses] // N_VIEWS == v).all()
    assert all(navigable(house_ii, v, h, e) == [] for h in range(12) for e in range(3))


# -- noise --------------------------------------------------------------------------------------


def test_step_poses_without_noise_is_the_table() -> None:
    house = generate_house(1)
    table = transitions(house)
    rng = np.random.default_rng(0)
    poses = rng.integers(house.n_poses, size=5000)
    actions = rng.integers(N_MOVES, size=5000)
    out = step_poses(table, poses, actions, np.random.default_rng(1), noise=0.0)
    np.testing.assert_array_equal(out, table.next_pose[poses, actions])


def test_step_poses_noise_fails_one_action_in_ten() -> None:
    """With noise 0.1 a `left` (which always changes the pose) stays put ≈ 10 % of the time."""
    house = generate_house(1)
    table = transitions(house)
    poses = np.random.default_rng(0).integers(house.n_poses, size=200_000)
    out = step_poses(table, poses, np.full_like(poses, int(L)), np.random.default_rng(1), 0.1)
    stayed = out == poses
    assert ((out == table.next_pose[poses, L]) | stayed).all()
    assert abs(stayed.mean() - 0.1) < 0.005


def _trajectory(house: House, noise: float, seed: int, actions: list[int]) -> list[Any]:
    env = NavigationEnv(house, noise=noise)
    target = env.targets[0]
    start = int(target.start_poses[len(target.start_poses) // 2])
    obs, info = env.reset(seed=seed, options={"target": target.category, "start_pose": start})
    out = [info["pose"]]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((info["pose"], reward, terminated, truncated, obs.tobytes()))
        if terminated or truncated:
            break
    return out


def test_noise_zero_makes_episodes_deterministic(house: House) -> None:
    """Without noise the seed only draws the start: fixed start + actions → fixed episode."""
    actions = np.random.default_rng(3).integers(N_MOVES, size=50).tolist()
    reference = _trajectory(house, 0.0, 0, actions)
    for seed in (1, 2, 12345):
        assert _trajectory(house, 0.0, seed, actions) == reference
    # the check has teeth: with noise the seed changes the episode
    assert any(_trajectory(house, 0.5, s, actions) != reference for s in (1, 2, 3))


# -- shortest paths -----------------------------------------------------------------------------


def bfs_distances(next_pose: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Reference: breadth-first search backwards from the target poses."""
    incoming: list[list[int]] = [[] for _ in range(next_pose.shape[0])]
    for p, row in enumerate(next_pose.tolist()):
        for q in row:
            incoming[q].append(p)
    dist = np.full(next_pose.shape[0], UNREACHABLE, dtype=np.int64)
    dist[targets] = 0
    queue = deque(int(t) for t in targets)
    while queue:
        q = queue.popleft()
        for p in incoming[q]:
            if dist[p] == UNREACHABLE:
                dist[p] = dist[q] + 1
                queue.append(p)
    return dist


def test_distances_equal_breadth_first_search(house: House) -> None:
    table = transitions(house)
    for target in choose_targets(house):
        dist = distances_to(table, target.poses)
        assert dist.dtype == np.int16
        np.testing.assert_array_equal(dist, bfs_distances(table.next_pose, target.poses))
        np.testing.assert_array_equal(dist, target.distance)


def test_optimal_actions_reduce_the_distance_by_one(house: House) -> None:
    table = transitions(house)
    for target in choose_targets(house):
        dist = target.distance.astype(np.int64)
        best = optimal_actions(table, target.distance)
        after = dist[table.next_pose]
        # Bellman: no action gains more than one, at a target nothing is to be done
        reachable = (dist > 0) & (dist < UNREACHABLE)
        assert (after[reachable] >= dist[reachable, None] - 1).all()
        chosen = after[np.arange(house.n_poses), best.astype(np.int64)]
        np.testing.assert_array_equal(chosen[reachable], dist[reachable] - 1)
        assert (best[~reachable] == -1).all()


@given(data=st.data())
@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_distance_decreases_by_exactly_one_along_a_shortest_path(
    house: House, data: st.DataObject
) -> None:
    table = transitions(house)
    targets = choose_targets(house)
    target = targets[data.draw(st.integers(0, len(targets) - 1), label="target")]
    start = int(data.draw(st.sampled_from(target.start_poses.tolist()), label="start"))
    path = shortest_path(table, target.distance, start)
    assert len(path) == target.distance[start]
    pose = start
    for a in path:
        nxt = int(table.next_pose[pose, a])
        assert target.distance[nxt] == target.distance[pose] - 1
        pose = nxt
    assert pose in set(target.poses.tolist())
    assert shortest_path(table, target.distance, start, max_len=2) == path[:2]


def test_shortest_path_from_an_unreachable_pose_is_empty(house_ii: House) -> None:
    target = choose_targets(house_ii)[0]
    start = house_ii.viewpoint_index[ISOLATED_VIEWPOINT] * N_VIEWS
    assert target.distance[start] == UNREACHABLE
    assert shortest_path(transitions(house_ii), target.distance, start) == []


# -- random actions never raise -----------------------------------------------------------------


@pytest.mark.parametrize("name", ["house-I", "house-II", "procedural-0", "procedural-object"])
def test_ten_thousand_random_actions_never_raise(name: str, request: pytest.FixtureRequest) -> None:
    if name == "procedural-object":
        house: str | House = generate_house(9)
    else:
        house = name
        if not name.startswith("procedural"):
            request.getfixturevalue("data_dir")
    env = gym.make("gvdn/Navigation-v0", house=house, data_dir=str(DATA_DIR))
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    viewpoints = set(env.unwrapped.house.viewpoint_index)
    episodes = 0
    for _ in range(10_000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward)
        assert info["pose"][0] in viewpoints and info["steps"] <= 50
        if terminated or truncated:
            episodes += 1
            obs, info = env.reset()
    assert episodes >= 10_000 // 50
    env.close()


# -- the oracle: the real MatterSim's transitions of house-I ------------------------------------


@pytest.fixture(scope="module")
def oracle(data_dir: Path) -> dict[str, Any]:
    """The recorded MatterSim table (see shared/data/mattersim/README.md); it ships with the
    house data, so it is there whenever `data_dir` is."""
    return json.loads(ORACLE.read_text())


def test_oracle_was_recorded_on_our_connectivity_files(
    oracle: dict[str, Any], data_dir: Path
) -> None:
    settings_ = oracle["settings"]
    assert settings_["cameraResolution"] == [640, 480] and settings_["cameraVFOV_deg"] == 60
    assert math.isclose(COS_HALF_HFOV, math.cos(HALF_HFOV))
    for scan, digest in settings_["connectivity_sha256"].items():
        data = (data_dir / "connectivity" / f"{scan}_connectivity.json").read_bytes()
        assert hashlib.sha256(data).hexdigest() == digest, f"{scan} connectivity differs"


def test_every_house_i_transition_equals_mattersim(oracle: dict[str, Any], house_i: House) -> None:
    """All viewpoints × 36 views × 5 actions, plus MatterSim's full navigable order."""
    recorded = oracle[HOUSE_I_SCAN]
    assert set(recorded) == set(house_i.viewpoint_index)
    nxt = transitions(house_i).next_pose
    mismatches = []
    for vp_id, views in recorded.items():
        v = house_i.viewpoint_index[vp_id]
        assert set(views) == {str(i) for i in range(N_VIEWS)}
        for view_key, entry in views.items():
            view = int(view_key)
            pose = v * N_VIEWS + view
            for a, name in enumerate(MOVE_NAMES):
                want_vp, want_view = entry[name]
                want = house_i.viewpoint_index[want_vp] * N_VIEWS + want_view
                if nxt[pose, a] != want:
                    mismatches.append((vp_id, view, name, entry[name]))
            ours = [vp_id] + [
                house_i.viewpoints[j].id for j in navigable(house_i, v, view % 12, view // 12)
            ]
            if ours != entry["navigable"]:
                mismatches.append((vp_id, view, "navigable", entry["navigable"]))
    assert mismatches == []


def test_oracle_exercises_elevation_dependent_forward(oracle: dict[str, Any]) -> None:
    """Elevation reorders candidates (stairs): the oracle holds such cases, so it tests them."""
    recorded = oracle[HOUSE_I_SCAN]
    depends = [
        (vp, h)
        for vp, views in recorded.items()
        for h in range(N_HEADINGS)
        if len({views[str(12 * e + h)]["forward"][0] for e in range(N_ELEVATIONS)}) > 1
    ]
    assert depends


@pytest.mark.parametrize("name", ["house-I", "house-II"])
def test_forward_no_op_counts_match_mattersim(
    name: str, oracle: dict[str, Any], request: pytest.FixtureRequest
) -> None:
    """The oracle's notes give MatterSim's count of no-op forwards for both scans."""
    house = request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[name])
    counts = {
        scan: (int(stay), int(total))
        for stay, total, scan in re.findall(
            r"(\d+)/(\d+) poses \((\w+)\)", " ".join(oracle["notes"])
        )
    }
    stays = int((transitions(house).next_pose[:, F] == np.arange(house.n_poses)).sum())
    assert (stays, house.n_poses) == counts[house.scan]


@pytest.mark.parametrize("name", ["house-I", "house-II"])
def test_no_near_ties_that_float32_could_flip(name: str, request: pytest.FixtureRequest) -> None:
    """MatterSim computes in float32: our float64 answer is the same only away from ties.

    Every neighbour is at least 1e-4 away from the field-of-view edge (in cosine) and the best
    forward candidate at least 1e-5 (in radians) ahead of the second, far beyond float32 error.
    """
    house = request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[name])
    for v, vp in enumerate(house.viewpoints):
        for h in range(N_HEADINGS):
            cam = math.pi / 2 - h * math.pi / 6
            for nid in vp.neighbors:
                q = house.viewpoints[house.viewpoint_index[nid]].position
                dx, dy = q[0] - vp.position[0], q[1] - vp.position[1]
                cos = (dx * math.cos(cam) + dy * math.sin(cam)) / math.hypot(dx, dy)
                assert abs(cos - COS_HALF_HFOV) > 1e-4, (vp.id, h, nid)
            for e in range(N_ELEVATIONS):
                keys = sorted(in_view_keys(house, v, h, e).values())
                assert len(keys) < 2 or keys[1] - keys[0] > 1e-5, (vp.id, h, e)


def test_float32_uniforms_are_single_draws_in_blocks() -> None:
    """`Float32Uniforms` hands out, and leaves the generator at, what one call per uniform
    would (the single env's noise, docs/design.md §14), across blocks and other draws."""
    from gvdn.world.navigation import Float32Uniforms

    a, b = np.random.default_rng(9), np.random.default_rng(9)
    blocks = Float32Uniforms(a)
    for k in (3, 0, 300, 1, 256, 17):
        ours = [blocks.next() for _ in range(k)]
        theirs = [float(b.random(dtype=np.float32)) for _ in range(k)]
        assert ours == theirs
        blocks.sync()
        assert a.integers(1000, size=3).tolist() == b.integers(1000, size=3).tolist()
        assert a.random() == b.random()
