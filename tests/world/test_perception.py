"""Perception (docs/design.md §4a) on the real data: the camera model against REVERIE, the rules of
line-of-sight sightings checked against the raw files, and the counts of both modes."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gvdn.errors import ConfigError
from gvdn.world.house import IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, N_VIEWS, House
from gvdn.world.perception import (
    DEFAULT_PERCEPTION,
    FOCAL_PX,
    PERCEPTIONS,
    Perception,
    make_perception,
    object_extents,
    perception_counts,
    sightings,
)
from gvdn.world.procedural import project_box

from ..conftest import SHARED_HOUSES

SCANS = {"house-I": "8194nk5LbLH", "house-II": "JF19kD82Mey"}


def raw_connectivity(data_dir: Path, house: House) -> dict[str, dict[str, Any]]:
    records = json.loads((data_dir / f"connectivity/{house.scan}_connectivity.json").read_text())
    ids = [r["image_id"] for r in records]
    return {
        r["image_id"]: {
            "position": np.array([r["pose"][3], r["pose"][7], r["pose"][11]]),
            "visible": {ids[j] for j, seen in enumerate(r["visible"]) if seen},
        }
        for r in records
        if r["included"]
    }


def expected_json(data_dir: Path, house: House) -> dict[str, Any]:
    return json.loads((SHARED_HOUSES / f"{house.name}.json").read_text())


# -- the camera --------------------------------------------------------------------------------


def border_free_boxes(data_dir: Path, house: House) -> list[tuple[str, int, int, list[int]]]:
    """(viewpoint, object, view, box) of every REVERIE box not touching the image border,
    read from the raw BBox files."""
    out = []
    for vp in house.viewpoints:
        entries = json.loads((data_dir / f"BBox/{house.scan}_{vp.id}.json").read_text())[vp.id]
        for oid, entry in entries.items():
            for view, (x, y, w, h) in zip(entry["visible_pos"], entry["bbox2d"], strict=True):
                if x > 0 and y > 0 and x + w < IMAGE_WIDTH_PX and y + h < IMAGE_HEIGHT_PX:
                    out.append((vp.id, int(oid), view, [x, y, w, h]))
    return out


def agreement(data_dir: Path, house: House, sx: int, sy: int, clockwise: int) -> float:
    """Share of border-free boxes holding the projected object centre (box widened by 10 px)
    under a sign convention: sx / sy mirror the image axes, clockwise = -1 turns headings
    counter-clockwise. Written from docs/design.md §4a's formulas, independently of the package."""
    positions = raw_connectivity(data_dir, house)
    centres = json.loads((data_dir / "reverie/objpos.json").read_text())[house.scan]
    f = 240 / math.tan(math.radians(30))
    boxes = border_free_boxes(data_dir, house)
    inside = 0
    for vp, oid, view, (x, y, w, h) in boxes:
        d = np.array(centres[str(oid)]) - positions[vp]["position"]
        theta = clockwise * math.radians(30 * (view % 12))
        phi = math.radians(30 * (view // 12 - 1))
        forward = np.array([math.sin(theta) * math.cos(phi), math.cos(theta) * math.cos(phi),
                            math.sin(phi)])  # fmt: skip
        right = np.array([math.cos(theta), -math.sin(theta), 0.0])
        up = np.cross(right, forward)
        depth = d @ forward
        if depth <= 0:
            continue
        u = 320 + sx * f * (d @ right) / depth
        v = 240 - sy * f * (d @ up) / depth
        inside += x - 10 <= u <= x + w + 10 and y - 10 <= v <= y + h + 10
    return inside / len(boxes)


def test_camera_model_agrees_with_reverie(data_dir: Path, real_house: House) -> None:
    """docs/design.md §4a: the projected centre lies in ≥ 85 % of the border-free boxes (measured
    86.2 % of 116 in house-I, 88.8 % of 161 in house-II); every mirrored convention at most
    29 %, so the test tells the right convention from the wrong ones."""
    assert len(border_free_boxes(data_dir, real_house)) > 100
    assert agreement(data_dir, real_house, 1, 1, 1) >= 0.85
    for sx, sy, clockwise in [(-1, 1, 1), (1, -1, 1), (-1, -1, 1), (1, 1, -1), (-1, 1, -1),
                              (1, -1, -1), (-1, -1, -1)]:  # fmt: skip
        assert agreement(data_dir, real_house, sx, sy, clockwise) <= 0.35, (sx, sy, clockwise)


def test_the_package_projects_as_the_spec_writes(data_dir: Path, real_house: House) -> None:
    """Line-of-sight boxes of objects without a REVERIE box at the view are centred on the
    the camera model's projection of the object centre (docs/design.md §4a) (up to rounding and clipping)."""
    perception = sightings(real_house, "line-of-sight")
    positions = raw_connectivity(data_dir, real_house)
    checked = 0
    for i in np.flatnonzero(~perception.annotated)[::7]:
        pose, oid = int(perception.pose[i]), int(perception.object_id[i])
        vp, view = real_house.viewpoints[pose // N_VIEWS].id, pose % N_VIEWS
        x, y, w, h = perception.box[i].tolist()
        if x == 0 or y == 0 or x + w == IMAGE_WIDTH_PX or y + h == IMAGE_HEIGHT_PX:
            continue  # clipped: no longer centred
        d = np.array(real_house.objects[oid].position) - positions[vp]["position"]
        theta, phi = math.radians(30 * (view % 12)), math.radians(30 * (view // 12 - 1))
        forward = np.array([math.sin(theta) * math.cos(phi), math.cos(theta) * math.cos(phi),
                            math.sin(phi)])  # fmt: skip
        right = np.array([math.cos(theta), -math.sin(theta), 0.0])
        up = np.cross(right, forward)
        u = 320 + FOCAL_PX * (d @ right) / (d @ forward)
        v = 240 - FOCAL_PX * (d @ up) / (d @ forward)
        assert abs(x + w / 2 - u) <= 1.0 and abs(y + h / 2 - v) <= 1.0
        checked += 1
    assert checked > 100


# -- line-of-sight rules -----------------------------------------------------------------------


def test_every_annotated_box_is_a_line_of_sight_sighting(real_house: House) -> None:
    seen = {
        (p, o): tuple(b)
        for p, o, b in zip(
            sightings(real_house, "line-of-sight").pose.tolist(),
            sightings(real_house, "line-of-sight").object_id.tolist(),
            sightings(real_house, "line-of-sight").box.tolist(),
            strict=True,
        )
    }
    n = 0
    for obj in real_house.objects:
        for vp, views in obj.views.items():
            base = real_house.viewpoint_index[vp] * N_VIEWS
            for view, box in zip(views.view_indices, views.boxes, strict=True):
                assert seen[(base + view, obj.id)] == tuple(box)  # REVERIE's box, as it is
                n += 1
    assert n == {"house-I": 512, "house-II": 673}[real_house.name]


def test_annotated_perception_is_reverie_exactly(real_house: House) -> None:
    annotated = sightings(real_house, "annotated")
    assert annotated.annotated.all()
    expected = sorted(
        (real_house.viewpoint_index[vp] * N_VIEWS + view, obj.id, tuple(box))
        for obj in real_house.objects
        for vp, views in obj.views.items()
        for view, box in zip(views.view_indices, views.boxes, strict=True)
    )
    got = [
        (p, o, tuple(b))
        for p, o, b in zip(
            annotated.pose.tolist(), annotated.object_id.tolist(), annotated.box.tolist(),
            strict=True,
        )
    ]  # fmt: skip
    assert got == expected


def test_line_of_sight_sightings_obey_range_and_occlusion(
    data_dir: Path, real_house: House
) -> None:
    """Each computed sighting: a named object, centre within 8 m of the camera, its nearest
    viewpoint (the data README's ``nearest_viewpoint``, read from house-*.json) is the robot's
    or in the robot's ``visible`` row of the raw connectivity file; box inside the image and
    at least 8 px on its shorter side; the distance is the camera-to-centre distance."""
    raw = raw_connectivity(data_dir, real_house)
    nearest = {
        o["id"]: o["nearest_viewpoint"] for o in expected_json(data_dir, real_house)["objects"]
    }
    seen = sightings(real_house, "line-of-sight")
    for record in seen.records():
        obj = real_house.objects[record["object"]]
        assert obj.category is not None and record["category"] == obj.category
        distance = float(
            np.linalg.norm(np.array(obj.position) - raw[record["viewpoint"]]["position"])
        )
        assert record["distance_m"] == pytest.approx(distance, abs=1e-3)
        x, y, w, h = record["box"]
        assert x >= 0 and y >= 0 and x + w <= IMAGE_WIDTH_PX and y + h <= IMAGE_HEIGHT_PX
        if record["source"] == "annotated":
            continue
        assert distance <= 8.0
        here = record["viewpoint"]
        assert nearest[obj.id] == here or nearest[obj.id] in raw[here]["visible"]
        assert min(w, h) >= 8


def test_line_of_sight_misses_nothing_the_rules_allow(data_dir: Path, house_ii: House) -> None:
    """The converse on house-II: every (viewpoint, named object) pair that passes rules 1–2
    and projects inside some view with a large enough box is seen at that view."""
    raw = raw_connectivity(data_dir, house_ii)
    nearest = {
        o["id"]: o["nearest_viewpoint"] for o in expected_json(data_dir, house_ii)["objects"]
    }
    rows = sightings(house_ii)
    seen = set(zip(rows.pose.tolist(), rows.object_id.tolist(), strict=True))
    extents = object_extents(house_ii)
    expected = 0
    for v, vp in enumerate(house_ii.viewpoints):
        for obj in house_ii.objects:
            if obj.category is None:
                continue
            d = np.array(obj.position) - raw[vp.id]["position"]
            if np.linalg.norm(d) > 8.0:
                continue
            if not (nearest[obj.id] == vp.id or nearest[obj.id] in raw[vp.id]["visible"]):
                continue
            for view in range(N_VIEWS):
                theta, phi = math.radians(30 * (view % 12)), math.radians(30 * (view // 12 - 1))
                forward = np.array([math.sin(theta) * math.cos(phi),
                                    math.cos(theta) * math.cos(phi), math.sin(phi)])  # fmt: skip
                right = np.array([math.cos(theta), -math.sin(theta), 0.0])
                z = d @ forward
                if z <= 0:
                    continue
                u = 320 + FOCAL_PX * (d @ right) / z
                vv = 240 - FOCAL_PX * (d @ np.cross(right, forward)) / z
                if not (0 <= u < 640 and 0 <= vv < 480):
                    continue
                w_px, h_px = (FOCAL_PX * e / z for e in extents[obj.id])
                w_clip = min(640, u + w_px / 2) - max(0, u - w_px / 2)
                h_clip = min(480, vv + h_px / 2) - max(0, vv - h_px / 2)
                if min(w_clip, h_clip) >= 9:  # a pixel of slack for rounding
                    assert (v * N_VIEWS + view, obj.id) in seen, (vp.id, view, obj.id)
                    expected += 1
    assert expected > 1000


def test_boxes_are_sized_by_the_objects_extent(door_house: House) -> None:
    """door_house's annotated boxes are exact projections of spheres of known radius (within
    4 m), so the extents the perception estimates can be checked: the sink's and the chairs'
    match their diameters, and their added boxes (farther than 4 m, through the door) are the
    true spheres' boxes within 2 px. The lamp and the clock hang at camera height, so their
    boxes in the ±30° views are cut in half by the image border and the median height comes
    out half the truth: the estimate's known bias (docs/perception.md), width unaffected."""
    radius = {"sink": 0.3, "lamp": 0.3, "clock": 0.3, "chair": 0.4}
    extents = object_extents(door_house)
    for obj in door_house.objects:
        width, height = extents[obj.id]
        diameter = 2 * radius[str(obj.category)]
        assert width == pytest.approx(diameter, rel=0.05)
        if obj.category in ("lamp", "clock"):
            assert height == pytest.approx(diameter / 2, rel=0.05)
        else:
            assert height == pytest.approx(diameter, rel=0.05)
    seen = sightings(door_house, "line-of-sight")
    checked = 0
    for i in np.flatnonzero(~seen.annotated):
        pose, oid = int(seen.pose[i]), int(seen.object_id[i])
        obj = door_house.objects[oid]
        x, y, w, h = seen.box[i].tolist()
        clipped = x == 0 or y == 0 or x + w == IMAGE_WIDTH_PX or y + h == IMAGE_HEIGHT_PX
        if obj.category in ("lamp", "clock") or clipped:
            continue
        vp = door_house.viewpoints[pose // N_VIEWS]
        exact = project_box(
            vp.position, pose % 12, pose % N_VIEWS // 12, obj.position, radius[str(obj.category)]
        )
        assert exact is not None
        assert abs(exact[2] - w) <= 2 and abs(exact[3] - h) <= 2, (exact, (x, y, w, h))
        checked += 1
    assert checked >= 5
    far = [s for s in seen.at(0 * N_VIEWS + 12 + 3) if s.category == "clock"]  # vp0 facing +x
    assert far and far[0].source == "line-of-sight" and far[0].distance_m == pytest.approx(7.5)


# -- counts ------------------------------------------------------------------------------------


MEASURED = {
    ("house-I", "annotated"): (62, 72, 0, 1),
    ("house-II", "annotated"): (64, 89, 0, 19),
    ("house-I", "line-of-sight"): (79, 401, 168, 0),
    ("house-II", "line-of-sight"): (95, 506, 194, 0),
}
"""(named objects seen, (viewpoint, object) pairs, pairs in another room, viewpoints seeing
nothing); the annotated figures are docs/design.md §4a's and the data README's"""


@pytest.mark.parametrize("mode", ["annotated", "line-of-sight"])
def test_counts_per_house_and_mode(real_house: House, mode: str) -> None:
    counts = perception_counts(real_house, mode)
    got = (
        counts["named_objects_seen"],
        counts["viewpoint_object_pairs"],
        counts["pairs_in_another_room"],
        counts["viewpoints_seeing_nothing"],
    )
    assert got == MEASURED[(real_house.name, mode)]
    assert counts["named_objects"] == {"house-I": 79, "house-II": 95}[real_house.name]


def test_a_shorter_range_sees_less(real_house: House) -> None:
    near = perception_counts(real_house, Perception(range_m=4.0))
    far = perception_counts(real_house, DEFAULT_PERCEPTION)
    assert near["viewpoint_object_pairs"] < far["viewpoint_object_pairs"]
    assert near["perception"] == "line-of-sight(range_m=4)"
    # docs/design.md §4a's prototype of rules 1-3 at 6 m: 365 pairs, 146 in another room, in house-I
    if real_house.name == "house-I":
        six = perception_counts(real_house, Perception(range_m=6.0, min_box_px=0))
        assert (six["viewpoint_object_pairs"], six["pairs_in_another_room"]) == (365, 146)


# -- the interface -----------------------------------------------------------------------------


def test_sightings_are_computed_once_per_house_and_perception(house_i: House) -> None:
    assert sightings(house_i) is sightings(house_i, "line-of-sight") is sightings(house_i, None)
    assert sightings(house_i, "annotated") is sightings(house_i, PERCEPTIONS["annotated"])
    assert sightings(house_i, Perception(range_m=5.0)) is not sightings(house_i)
    assert not sightings(house_i).box.flags.writeable


def test_at_returns_the_records_of_one_pose(house_i: House) -> None:
    seen = sightings(house_i)
    pose = int(seen.pose[len(seen) // 2])
    records = seen.at(pose)
    assert records and all(r.source in ("annotated", "line-of-sight") for r in records)
    assert [r.object_id for r in records] == sorted(r.object_id for r in records)
    assert sum(len(seen.at(p)) for p in range(house_i.n_poses)) == len(seen)


@pytest.mark.parametrize("bad", ["x-ray", "", "Line-of-sight"])
def test_unknown_perception_is_a_config_error(bad: str) -> None:
    with pytest.raises(ConfigError, match="unknown perception") as caught:
        make_perception(bad)
    assert "\n" not in str(caught.value) and "line-of-sight or annotated" in str(caught.value)


@pytest.mark.parametrize(
    "fields", [{"range_m": 0.0}, {"min_box_px": -1}, {"default_extent_m": -0.5}, {"mode": "eyes"}]
)
def test_bad_perception_parameters_are_config_errors(fields: dict[str, Any]) -> None:
    with pytest.raises(ConfigError):
        Perception(**fields)


def test_procedural_houses_have_a_line_of_sight(small_house: House) -> None:
    """Own room, and rooms through a door on the same floor: a symmetric relation here."""
    index = small_house.viewpoint_index
    for vp in small_house.viewpoints:
        assert vp.id not in vp.line_of_sight
        for other in vp.line_of_sight:
            o = small_house.viewpoints[index[other]]
            assert o.region == vp.region or o.floor == vp.floor
            assert vp.id in o.line_of_sight
        same_room = {v.id for v in small_house.viewpoints if v.region == vp.region} - {vp.id}
        assert same_room <= set(vp.line_of_sight)
    assert (
        perception_counts(small_house)["viewpoint_object_pairs"]
        >= perception_counts(small_house, "annotated")["viewpoint_object_pairs"]
    )
