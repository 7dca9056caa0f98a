"""Procedural houses: deterministic per seed, and as well-formed as the real ones.

The same invariant checks run on generated houses (hypothesis over seeds and sizes) and on the
two real houses, so the generator cannot drift into a world the real data never produces.
"""

from __future__ import annotations

import subprocess
import sys
from collections import deque

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gvdn.world import House, generate_house
from gvdn.world.house import IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, N_VIEWS

HOUSE_II_ISOLATED = "2ade9ff61be94782b425dd9f04d7847d"


# Invariants ---------------------------------------------------------------------------------


def components(house: House) -> list[set[str]]:
    """Connected components of the navigation graph."""
    seen: set[str] = set()
    out = []
    for vp in house.viewpoints:
        if vp.id in seen:
            continue
        part, queue = {vp.id}, deque([vp.id])
        while queue:
            for n in house.viewpoint(queue.popleft()).neighbors:
                if n not in part:
                    part.add(n)
                    queue.append(n)
        seen |= part
        out.append(part)
    return out


def assert_graph(house: House) -> None:
    ids = [vp.id for vp in house.viewpoints]
    assert len(set(ids)) == len(ids), "duplicate viewpoint ids"
    for vp in house.viewpoints:
        assert vp.id not in vp.neighbors, f"self loop at {vp.id}"
        assert list(vp.neighbors) == sorted(set(vp.neighbors))
        for n in vp.neighbors:
            assert vp.id in house.viewpoint(n).neighbors, f"asymmetric edge {vp.id} -> {n}"


def assert_rooms(house: House) -> None:
    assert [r.id for r in house.rooms] == list(range(len(house.rooms)))
    members = [v for r in house.rooms for v in r.all_viewpoints]
    assert sorted(members) == sorted(vp.id for vp in house.viewpoints), "rooms partition vps"
    for vp in house.viewpoints:
        assert 0 <= vp.region < len(house.rooms)
        assert vp.id in house.rooms[vp.region].all_viewpoints
        assert 0 <= vp.floor < house.n_floors
    for room in house.rooms:
        assert room.floor is None if not room.all_viewpoints else 0 <= room.floor < house.n_floors


def assert_objects(house: House) -> None:
    for obj in house.objects:
        assert 0 <= obj.region < len(house.rooms), f"object {obj.id} in no room"
        assert 0 <= obj.floor < house.n_floors
        assert obj.category is None or obj.category in house.vocabulary
        for vp_id, views in obj.views.items():
            assert vp_id in house.viewpoint_index
            assert len(views.view_indices) == len(views.boxes) > 0
            assert len(set(views.view_indices)) == len(views.view_indices)
            for index, (x, y, w, h) in zip(views.view_indices, views.boxes, strict=True):
                assert 0 <= index < N_VIEWS
                assert w >= 1 and h >= 1
                assert 0 <= x and x + w <= IMAGE_WIDTH_PX, (obj.id, vp_id, index)
                assert 0 <= y and y + h <= IMAGE_HEIGHT_PX, (obj.id, vp_id, index)
    for vp_id, ids in house.objects_visible.items():
        assert all(vp_id in house.objects[i].views for i in ids)


def assert_house_invariants(house: House) -> None:
    assert_graph(house)
    assert_rooms(house)
    assert_objects(house)
    assert list(house.floor_heights_m) == sorted(house.floor_heights_m)


# Procedural houses --------------------------------------------------------------------------


sizes = st.fixed_dictionaries(
    {
        "n_floors": st.integers(1, 3),
        "rooms_per_floor": st.integers(1, 4),
        "viewpoints_per_room": st.integers(1, 4),
        "objects_per_room": st.integers(0, 5),
        "n_categories": st.integers(1, 30),
    }
)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=sizes)
def test_generated_houses_satisfy_the_invariants(seed: int, size: dict[str, int]) -> None:
    house = generate_house(seed, **size)
    assert_house_invariants(house)
    assert len(components(house)) == 1, "generated houses are connected"
    floors, per_floor = size["n_floors"], size["rooms_per_floor"]
    assert house.n_floors == floors
    assert len(house.rooms) == floors * per_floor + (floors - 1)  # + one stairs room per gap
    assert len(house.objects) == len(house.rooms) * size["objects_per_room"]
    assert len(house.vocabulary) <= max(2, size["n_categories"])
    assert {r.label for r in house.rooms[floors * per_floor :]} <= {"stairs"}
    for room in house.rooms[: floors * per_floor]:  # k-means floors recover the layout
        floor = room.id // per_floor
        assert room.floor == floor
        assert {house.viewpoint(v).floor for v in room.viewpoints} == {floor}


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=sizes)
def test_same_seed_same_house(seed: int, size: dict[str, int]) -> None:
    a, b = generate_house(seed, **size), generate_house(seed, **size)
    assert a == b
    assert repr(a) == repr(b)


def test_equality_ignores_the_cache() -> None:
    a, b = generate_house(0), generate_house(0)
    a.cache["navigation"] = object()
    assert a == b and repr(a) == repr(b)
    assert a is not b and b.cache == {}


@pytest.mark.parametrize(("s1", "s2"), [(0, 1), (1, 2), (0, 2**31), (7, 8)])
def test_different_seeds_differ(s1: int, s2: int) -> None:
    a, b = generate_house(s1), generate_house(s2)
    assert a != b
    assert [vp.position for vp in a.viewpoints] != [vp.position for vp in b.viewpoints]


def test_deterministic_across_processes() -> None:
    """Nothing may depend on hash randomisation or process state."""
    code = (
        "import hashlib; from gvdn.world import generate_house; "
        "print(hashlib.sha256(repr(generate_house(3)).encode()).hexdigest())"
    )
    digests = {
        subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONHASHSEED": str(seed), "PATH": ""},
            timeout=120,
        ).stdout.strip()
        for seed in (1, 2)
    }
    assert len(digests) == 1


def test_default_house_is_useful() -> None:
    """The fixture house has stairs between floors, objects seen through doors, and targets."""
    house = generate_house(0)
    assert house.n_floors == 2
    stairs = [r for r in house.rooms if r.label == "stairs"]
    assert stairs
    heights = {round(house.viewpoint(v).position[2], 3) for v in stairs[0].viewpoints}
    assert len(heights) == 2  # stair viewpoints step between the floors
    seen_elsewhere = [
        o for o in house.objects if any(house.viewpoint(v).region != o.region for v in o.views)
    ]
    assert seen_elsewhere, "some object must be visible from another room (the dialog's point)"
    single = [c for c, ids in house.categories.items() if len(ids) == 1]
    assert single, "single-instance categories are the targets"


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError):
        generate_house(0, n_floors=0)
    with pytest.raises(ValueError):
        generate_house(0, viewpoints_per_room=0)


# The real houses, same checks ------------------------------------------------------------


def test_real_houses_satisfy_the_invariants(real_house: House) -> None:
    assert_house_invariants(real_house)
    parts = sorted(components(real_house), key=len, reverse=True)
    isolated = {vp.id for vp in real_house.viewpoints if not vp.neighbors}
    if real_house.name == "house-II":  # data README §7: one isolated viewpoint
        assert [len(p) for p in parts] == [49, 1]
        assert isolated == {HOUSE_II_ISOLATED}
    else:
        assert [len(p) for p in parts] == [20]
        assert isolated == set()
