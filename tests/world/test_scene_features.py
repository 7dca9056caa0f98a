"""The ``scene`` visual features (docs/design.md §4's new default): fixed size, built from the
perception's sightings and the geometry, neighbouring headings alike, blank views distinct."""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.world import generate_house, load_house
from gvdn.world.features import feature_table
from gvdn.world.glove import embed
from gvdn.world.house import IMAGE_AREA_PX, N_VIEWS, House
from gvdn.world.perception import sightings
from gvdn.world.scene_features import (
    N_COLUMNS,
    PARTS,
    SCENE_DIM,
    WORD_DIM,
    SceneFeatures,
    word_projection,
)

WORDS = PARTS["objects"]
COVERAGE = PARTS["coverage"]
LAYOUT = slice(PARTS["in sight"].start, PARTS["stuff"].stop)
"""in sight, navigable, stuff: soft counts in [0, 1]"""
ROOM = PARTS["room ahead"]
ELEVATION = PARTS["elevation"]
APPEARANCE = PARTS["appearance"]


@pytest.fixture(scope="module", params=["house-I", "house-II", "procedural-0"])
def any_house(request: pytest.FixtureRequest) -> House:
    if request.param == "procedural-0":
        return generate_house(0)
    return request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[request.param])


def cosine(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-12)


def test_same_dimension_in_every_house(any_house: House) -> None:
    table = feature_table(any_house, "scene")
    assert table.shape == (any_house.n_poses, SCENE_DIM) == (any_house.n_poses, 144)
    assert table.dtype == np.float32 and np.isfinite(table).all()
    assert not table.flags.writeable
    assert feature_table(any_house, "scene", "line-of-sight") is table
    other = generate_house(5, n_floors=1, rooms_per_floor=4, objects_per_room=8, n_categories=25)
    assert len(other.vocabulary) != len(any_house.vocabulary)
    assert feature_table(other, "scene").shape[1] == SCENE_DIM


def test_neighbouring_headings_are_more_alike_than_random_pairs(any_house: House) -> None:
    """Two headings 30° apart share about 60 % of their 75° wide image (docs/design.md §4)."""
    table = feature_table(any_house, "scene").astype(np.float64)
    pose = np.arange(any_house.n_poses)
    right = pose // 12 * 12 + (pose % 12 + 1) % 12
    rng = np.random.default_rng(0)
    other = rng.integers(any_house.n_poses, size=(20, any_house.n_poses))
    neighbours = cosine(table[pose], table[right]).mean()
    random = np.mean([cosine(table[pose], table[o]).mean() for o in other])
    assert neighbours > random + 0.2, (neighbours, random)


def test_views_that_see_nothing_still_differ(any_house: House) -> None:
    """Every pose of a viewpoint has its own feature, the views without any sighting too."""
    table = feature_table(any_house, "scene")
    seen = sightings(any_house)
    blank = 0
    for v in range(any_house.n_viewpoints):
        rows = table[v * N_VIEWS : (v + 1) * N_VIEWS]
        assert np.unique(rows, axis=0).shape[0] == N_VIEWS
        blank += sum(
            seen.start[p] == seen.start[p + 1] for p in range(v * N_VIEWS, (v + 1) * N_VIEWS)
        )
    assert blank > 0 or any_house.name.startswith("procedural")


def test_blank_views_of_house_ii_differ(house_ii: House) -> None:
    """The same on house-II's poses that see no named object under either perception."""
    table = feature_table(house_ii, "scene")
    for mode in ("line-of-sight", "annotated"):
        seen = sightings(house_ii, mode)
        blank = np.flatnonzero(seen.start[1:] == seen.start[:-1])
        assert blank.size > 100
        by_viewpoint: dict[int, list[int]] = {}
        for p in blank.tolist():
            by_viewpoint.setdefault(p // N_VIEWS, []).append(p)
        for poses in by_viewpoint.values():
            assert np.unique(table[poses], axis=0).shape[0] == len(poses)


def test_object_columns_are_the_projected_word_of_what_is_seen(house_i: House) -> None:
    """A view seeing exactly one object: its column words are that category's projected
    GloVe vector where the box overlaps the column, zero elsewhere; coverage = sqrt(share)."""
    table = feature_table(house_i, "scene")
    seen = sightings(house_i)
    vector = None
    checked = 0
    for pose in range(house_i.n_poses):
        records = seen.at(pose)
        if len(records) != 1:
            continue
        (s,) = records
        vector = embed(s.category).astype(np.float64) @ word_projection()
        x, _, w, h = s.box
        for c in range(N_COLUMNS):
            lo, hi = c * 640 / 3, (c + 1) * 640 / 3
            overlap = max(0.0, min(x + w, hi) - max(x, lo))
            words = table[pose, c * WORD_DIM : (c + 1) * WORD_DIM]
            coverage = table[pose, COVERAGE][c]
            if overlap * h > 0:
                np.testing.assert_allclose(words, vector, rtol=1e-5, atol=1e-5)
                share = min(1.0, overlap * h / (IMAGE_AREA_PX / 3))
                assert coverage == pytest.approx(np.sqrt(share), rel=1e-5)
            else:
                assert not words.any() and coverage == 0
        checked += 1
    assert checked > 20


def test_perception_changes_the_objects_not_the_layout(house_ii: House) -> None:
    los = feature_table(house_ii, "scene", "line-of-sight")
    annotated = feature_table(house_ii, "scene", "annotated")
    assert not np.array_equal(los[:, WORDS], annotated[:, WORDS])
    np.testing.assert_array_equal(los[:, LAYOUT], annotated[:, LAYOUT])
    # line of sight sees in more views
    assert (los[:, COVERAGE].sum(1) > 0).sum() > (annotated[:, COVERAGE].sum(1) > 0).sum()


def test_layout_room_and_elevation_parts(any_house: House) -> None:
    table = feature_table(any_house, "scene")
    assert (table[:, LAYOUT] >= 0).all() and (table[:, LAYOUT] <= 1).all()
    assert (np.abs(table[:, ROOM]) <= 1 + 1e-6).all()
    elevation = np.arange(any_house.n_poses) % N_VIEWS // 12
    np.testing.assert_array_equal(table[:, ELEVATION].argmax(1), elevation)
    np.testing.assert_array_equal(table[:, ELEVATION].sum(1), 1)
    # the room part turns with the heading: turning right by 30° moves the room 30° left
    room = table[:12, ROOM].astype(np.float64)
    norms = np.linalg.norm(room, axis=1)
    if norms[0] > 1e-3:
        angles = np.degrees(np.arctan2(room[:, 1], room[:, 0]))
        steps = (np.diff(angles) + 180) % 360 - 180
        np.testing.assert_allclose(steps, -30.0, atol=1e-3)


def test_navigable_layout_sees_where_forward_goes(house_i: House) -> None:
    """A pose whose `forward` moves (a navigable neighbour in the field of view) has a
    non-zero navigable part; one whose `forward` is a no-op has none in view."""
    from gvdn.world.navigation import Move, transitions

    table = feature_table(house_i, "scene")
    navigable = PARTS["navigable"]
    moves = transitions(house_i).next_pose[:, Move.FORWARD] != np.arange(house_i.n_poses)
    np.testing.assert_array_equal(table[:, navigable].sum(1) > 0, moves)


def test_scene_table_is_deterministic(house_i: House) -> None:
    fresh = load_house("house-I")
    np.testing.assert_array_equal(SceneFeatures().table(fresh), feature_table(house_i, "scene"))


def test_appearance_is_shared_by_a_viewpoints_views_and_alike_nearby(house_ii: House) -> None:
    """The appearance stand-in: one code per viewpoint, the same for its 36 views; two
    viewpoints of one room less than 2 m apart are more alike than viewpoints of different
    rooms."""
    table = feature_table(house_ii, "scene")[:, APPEARANCE].astype(np.float64)
    codes = table[::N_VIEWS]
    for v in range(house_ii.n_viewpoints):
        assert (table[v * N_VIEWS : (v + 1) * N_VIEWS] == codes[v]).all()
    near, apart = [], []
    for i, a in enumerate(house_ii.viewpoints):
        for j, b in enumerate(house_ii.viewpoints[:i]):
            c = float(cosine(codes[[i]], codes[[j]])[0])
            if a.region == b.region and np.linalg.norm(np.subtract(a.position, b.position)) < 2:
                near.append(c)
            elif a.region != b.region:
                apart.append(c)
    assert len(near) >= 5 and np.mean(near) > np.mean(apart) + 0.3


def test_no_appearance_variant_is_the_rest_of_the_feature(house_i: House) -> None:
    from gvdn.world.features import make_visual

    assert make_visual("scene") == SceneFeatures()
    bare = feature_table(house_i, "scene:no-appearance")
    assert bare.shape == (house_i.n_poses, APPEARANCE.start) == (house_i.n_poses, 128)
    assert make_visual("scene:no-appearance").dim() == 128 == SceneFeatures(appearance=False).dim()
    np.testing.assert_array_equal(bare, feature_table(house_i, "scene")[:, : APPEARANCE.start])
