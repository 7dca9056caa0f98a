"""The task of docs/design.md §3: the target rule, target poses and start poses, on the real houses.

The rule is re-derived here from the raw object annotations (single-instance categories,
boxes holding the image centre, reachability) and compared with `choose_targets`.
"""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.envs import NavigationEnv
from gvdn.errors import ConfigError
from gvdn.world import generate_house
from gvdn.world.house import N_VIEWS, House, HouseObject, ObjectViews
from gvdn.world.task import (
    MAX_START_DISTANCE,
    box_contains_centre,
    candidate_targets,
    choose_targets,
    make_target,
    target_poses,
)

ISOLATED_VIEWPOINT = "2ade9ff61be94782b425dd9f04d7847d"
CHOSEN = {
    "house-I": ["kitchen counter", "fireplace", "kitchen island", "countertop"],
    "house-II": ["photo", "stand", "countertop", "fireplace"],
}
"""what the default rule picks (documented in docs/navigation.md)"""


def centred_poses(house: House, obj: HouseObject) -> set[int]:
    """Reference: the poses whose annotated box of ``obj`` holds the pixel (320, 240)."""
    return {
        house.viewpoint_index[vp] * N_VIEWS + view
        for vp, views in obj.views.items()
        for view, (x, y, w, h) in zip(views.view_indices, views.boxes, strict=True)
        if x <= 320 <= x + w and y <= 240 <= y + h
    }


def test_three_to_six_single_instance_targets(real_house: House) -> None:
    targets = choose_targets(real_house)
    assert 3 <= len(targets) <= 6
    assert [t.category for t in targets] == CHOSEN[real_house.name]
    for t in targets:
        assert real_house.categories[t.category] == (t.object_id,)
        assert real_house.objects[t.object_id].category == t.category


def test_targets_are_reachable_from_a_tenth_of_the_poses(real_house: House) -> None:
    for t in choose_targets(real_house):
        reach = np.count_nonzero((t.distance >= 1) & (t.distance <= MAX_START_DISTANCE))
        assert t.start_poses.size >= 0.1 * real_house.n_poses
        assert reach >= t.start_poses.size


def test_target_poses_face_the_object(real_house: House) -> None:
    """A target pose is exactly a view whose box of the object contains the image centre."""
    for t in choose_targets(real_house):
        obj = real_house.objects[t.object_id]
        assert set(t.poses.tolist()) == centred_poses(real_house, obj)
        assert t.centred_views == len(t.poses)
        np.testing.assert_array_equal(np.flatnonzero(t.distance == 0), t.poses)


def test_rule_ranks_by_centred_views_then_box_area(real_house: House) -> None:
    """Re-derive the ranking from the annotations and compare with the chosen targets."""
    ranked = []
    for category, ids in real_house.categories.items():
        obj = real_house.objects[ids[0]]
        if len(ids) != 1 or not obj.views:
            continue
        target = make_target(real_house, category)
        if target.start_poses.size < 0.1 * real_house.n_poses:
            continue
        largest = max(w * h for vw in obj.views.values() for _, _, w, h in vw.boxes)
        ranked.append((-len(centred_poses(real_house, obj)), -largest, category))
    expected = [category for _, _, category in sorted(ranked)[:4]]
    assert [t.category for t in choose_targets(real_house)] == expected


def test_separator_is_excluded_because_only_the_isolated_viewpoint_sees_it(house_ii: House) -> None:
    """house-II's top-ranked category fails the reachability clause (docs/design.md §3)."""
    top = candidate_targets(house_ii)[0]
    assert top.category == "separator"
    isolated = house_ii.viewpoint_index[ISOLATED_VIEWPOINT]
    assert set((top.poses // N_VIEWS).tolist()) == {isolated}
    assert top.start_poses.size == 0
    assert "separator" not in [t.category for t in choose_targets(house_ii)]
    assert top.centred_views > max(t.centred_views for t in choose_targets(house_ii))


def test_object_without_a_centred_box_uses_its_largest_box_view(house_i: House) -> None:
    vp = house_i.viewpoints[3].id
    obj = HouseObject(
        id=10_000,
        category="thing",
        position=(0.0, 0.0, 0.0),
        floor=0,
        region=0,
        region_method="placed",
        views={
            vp: ObjectViews(
                view_indices=(4, 17, 30), boxes=((0, 0, 50, 50), (0, 0, 90, 80), (600, 0, 40, 40))
            )
        },
    )
    assert not any(box_contains_centre(b) for b in obj.views[vp].boxes)
    np.testing.assert_array_equal(target_poses(house_i, obj), [3 * N_VIEWS + 17])


def test_box_contains_centre_edges_are_inclusive() -> None:
    assert box_contains_centre((320, 240, 0, 0))
    assert box_contains_centre((300, 200, 20, 40))
    assert not box_contains_centre((321, 0, 100, 480))
    assert not box_contains_centre((0, 0, 640, 239))


def test_start_poses_are_all_poses_one_to_fifteen_away(real_house: House) -> None:
    """Start poses: exactly the poses 1..15 optimal actions away, at connected viewpoints."""
    connected = np.repeat([bool(vp.neighbors) for vp in real_house.viewpoints], N_VIEWS)
    for t in choose_targets(real_house):
        d = t.distance[t.start_poses]
        assert d.min() >= 1 and d.max() <= MAX_START_DISTANCE
        expected = np.flatnonzero((t.distance >= 1) & (t.distance <= 15) & connected)
        np.testing.assert_array_equal(t.start_poses, expected)


def test_starts_never_at_the_isolated_viewpoint(house_ii: House) -> None:
    isolated = house_ii.viewpoint_index[ISOLATED_VIEWPOINT]
    for t in candidate_targets(house_ii):
        assert not (t.start_poses // N_VIEWS == isolated).any()
    env = NavigationEnv(house_ii)
    for seed in range(300):
        _, info = env.reset(seed=seed)
        assert info["pose"][0] != ISOLATED_VIEWPOINT
        assert 1 <= info["optimal_distance"] <= MAX_START_DISTANCE


def test_reset_samples_target_and_start_uniformly(real_house: House) -> None:
    """Uniform target then uniform start: the empirical mean distance matches the rule's."""
    env = NavigationEnv(real_house)
    targets = {t.category: t for t in env.targets}
    distances, counts = [], dict.fromkeys(targets, 0)
    env.reset(seed=0)
    for _ in range(4000):
        _, info = env.reset()
        target = targets[info["target"]]
        pose = env.unwrapped.pose
        assert pose in set(target.start_poses.tolist())
        assert info["optimal_distance"] == target.distance[pose]
        distances.append(info["optimal_distance"])
        counts[info["target"]] += 1
    expected = np.mean([t.mean_optimal_distance for t in targets.values()])
    assert abs(np.mean(distances) - expected) < 0.3
    assert min(counts.values()) > 4000 / len(targets) * 0.8


def test_mean_optimal_distance_is_within_one_to_fifteen(real_house: House) -> None:
    means = [t.mean_optimal_distance for t in choose_targets(real_house)]
    assert all(1 <= m <= 15 for m in means)
    assert 1 <= float(np.mean(means)) <= 15


def test_configured_categories_override_the_rule(house_i: House) -> None:
    chosen = choose_targets(house_i, categories=["fan", "fireplace"])
    assert [t.category for t in chosen] == ["fan", "fireplace"]
    three = [t.category for t in choose_targets(house_i, n_targets=3)]
    assert three == [t.category for t in choose_targets(house_i)[:3]]


def test_targets_can_be_looked_up_in_lists_and_dicts(house_i: House) -> None:
    targets = choose_targets(house_i)
    last = targets[-1]
    assert targets.index(last) == len(targets) - 1
    assert last in targets and {last: 1}[last] == 1


def test_bad_categories_are_config_errors(house_i: House) -> None:
    multi = next(c for c, ids in house_i.categories.items() if len(ids) > 1)
    with pytest.raises(ConfigError, match="need 1"):
        make_target(house_i, multi)
    with pytest.raises(ConfigError, match="no object"):
        make_target(house_i, "unicorn")


def test_procedural_houses_have_targets() -> None:
    for seed in range(5):
        house = generate_house(seed)
        targets = choose_targets(house)
        assert 1 <= len(targets) <= 4
        for t in targets:
            assert len(house.categories[t.category]) == 1
            assert t.start_poses.size >= 0.1 * house.n_poses
