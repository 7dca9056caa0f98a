"""`gvdn houses --json` against the statistics table of the data README (§6) and the issue's shape.

The expected numbers are read from the README itself, so the test checks the CLI against the
document a user reads, and pinned to the paper's numbers so that a parsing slip cannot make
the comparison vacuous.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from gvdn.world import House

from ..conftest import SHARED_HOUSES

HOUSES = ("house-I", "house-II")
PAPER = {"house-I": (20, 8, 200), "house-II": (50, 15, 274)}  # viewpoints, rooms, objects


def run_houses(data_dir: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "GVDN_DATA_DIR": str(data_dir)}
    return subprocess.run(
        [sys.executable, "-m", "gvdn", "houses", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=True,
    )


@pytest.fixture(scope="module")
def summaries(data_dir: Path) -> dict[str, dict[str, Any]]:
    """`gvdn houses --json`, by house name."""
    done = run_houses(data_dir, "--json")
    document = json.loads(done.stdout)
    assert set(document) == {"houses"}
    return {h["name"]: h for h in document["houses"]}


@pytest.fixture(scope="module")
def readme(data_dir: Path) -> dict[str, dict[str, str]]:
    """The §6 table of the data README: row title → {house name: cell}."""
    text = (SHARED_HOUSES / "README.md").read_text()
    section = text.split("## 6.", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0] and not cells[0].startswith("-"):
            rows[cells[0]] = dict(zip(HOUSES, cells[1:], strict=True))
    return rows


def ints(cell: str) -> list[int]:
    return [int(x) for x in re.findall(r"\d+", cell)]


@pytest.mark.parametrize("name", HOUSES)
def test_paper_numbers(summaries: dict[str, dict[str, Any]], name: str) -> None:
    s = summaries[name]
    assert (s["viewpoints"], len(s["rooms"]), s["objects"]) == PAPER[name]


@pytest.mark.parametrize("name", HOUSES)
def test_counts_match_the_readme(
    summaries: dict[str, dict[str, Any]], readme: dict[str, dict[str, str]], name: str
) -> None:
    s = summaries[name]
    assert s["viewpoints"] == ints(readme["viewpoints (all `included`)"][name])[0]
    floors, *per_floor = ints(readme["floors (viewpoints per floor)"][name])
    assert (s["floors"], s["viewpoints_per_floor"]) == (floors, per_floor)
    assert len(s["rooms"]) == ints(readme["Matterport regions"][name])[0]
    assert s["objects"] == ints(readme["Matterport objects (ids in `objpos.json`)"][name])[0]
    with_views = ints(readme["objects with at least one REVERIE view"][name])[0]
    assert s["objects_with_views"] == with_views
    assert s["categories"] == ints(readme["distinct categories (all / visible objects)"][name])[0]
    assert s["diameter"] == ints(readme["diameter in hops (largest component)"][name])[0]


@pytest.mark.parametrize("name", HOUSES)
def test_rooms_match_the_readme(
    summaries: dict[str, dict[str, Any]], readme: dict[str, dict[str, str]], name: str
) -> None:
    """Viewpoints per region, derived ones included ("8 (+1 derived)" lists 9)."""
    cell = readme["viewpoints per region"][name]
    expected = [sum(ints(part)) for part in cell.split(",")]  # "8 (+1 derived)" → 9
    rooms = summaries[name]["rooms"]
    assert [len(r["viewpoints"]) for r in rooms] == expected
    with_vps = ints(readme["regions containing viewpoints"][name])[0]
    assert sum(bool(r["viewpoints"]) for r in rooms) == with_vps
    labelled = ints(readme["labelled regions"][name])[0]
    assert sum(r["label"] is not None for r in rooms) == labelled


def test_readme_rows_as_the_issue_states_them(readme: dict[str, dict[str, str]]) -> None:
    """The README's per-region row is what the issue quotes (guards the parser above)."""
    row = readme["viewpoints per region"]
    assert row["house-I"] == "4, 2, 2, 4, 7, 0, 1, 0"
    assert row["house-II"] == "4, 3, 0, 1, 0, 3, 10, 8 (+1 derived), 4, 1, 3, 2, 1, 7, 2"


@pytest.mark.parametrize("name", HOUSES)
def test_json_shape(summaries: dict[str, dict[str, Any]], name: str) -> None:
    s = summaries[name]
    required = {
        "name", "scan", "viewpoints", "floors", "rooms", "objects", "categories", "targets",
        "mean_optimal_distance", "diameter",
    }  # fmt: skip
    assert required <= set(s)
    assert isinstance(s["name"], str) and isinstance(s["scan"], str)
    for key in ("viewpoints", "floors", "objects", "categories", "diameter"):
        assert isinstance(s[key], int) and not isinstance(s[key], bool), key
    assert isinstance(s["mean_optimal_distance"], float)
    for i, room in enumerate(s["rooms"]):
        assert {"id", "label", "viewpoints"} <= set(room)
        assert room["id"] == i
        assert room["label"] is None or isinstance(room["label"], str)
        assert all(isinstance(v, str) for v in room["viewpoints"])
    for target in s["targets"]:
        assert {"category", "target_poses"} <= set(target)
        assert isinstance(target["category"], str) and isinstance(target["target_poses"], int)


@pytest.mark.parametrize("name", HOUSES)
def test_rooms_partition_the_viewpoints(
    summaries: dict[str, dict[str, Any]], name: str, request: pytest.FixtureRequest
) -> None:
    house: House = request.getfixturevalue("house_i" if name == "house-I" else "house_ii")
    listed = [v for r in summaries[name]["rooms"] for v in r["viewpoints"]]
    assert sorted(listed) == sorted(vp.id for vp in house.viewpoints)
    for room in summaries[name]["rooms"]:
        assert room["label"] == house.rooms[room["id"]].label


@pytest.mark.parametrize("name", HOUSES)
def test_targets_and_distances(
    summaries: dict[str, dict[str, Any]], name: str, request: pytest.FixtureRequest
) -> None:
    house: House = request.getfixturevalue("house_i" if name == "house-I" else "house_ii")
    s = summaries[name]
    targets = s["targets"]
    assert 3 <= len(targets) <= 6
    categories = [t["category"] for t in targets]
    assert len(set(categories)) == len(categories)
    for t in targets:
        assert t["target_poses"] >= 1
        assert len(house.categories[t["category"]]) == 1  # single-instance categories only
    assert 1 <= s["mean_optimal_distance"] <= 15
    assert s["scan"] == house.scan and s["categories"] == len(house.vocabulary)


def test_text_output(data_dir: Path) -> None:
    out = run_houses(data_dir, "--house", "house-II").stdout
    assert out.startswith("house-II (scan JF19kD82Mey)")
    assert "viewpoints 50, floors 2 (28 / 22 viewpoints)" in out
    assert "rooms 15:" in out and "objects 274" in out and "categories 38" in out
    assert "line-of-sight  95 named objects seen, 506 (viewpoint, object) pairs" in out


def test_perception_counts_under_both_modes(summaries: dict[str, dict[str, Any]]) -> None:
    """`gvdn houses --json` carries `gvdn perception`'s counts per mode (docs/design.md §4a)."""
    expected = {
        "house-I": {"annotated": (62, 72, 0, 1), "line-of-sight": (79, 401, 168, 0)},
        "house-II": {"annotated": (64, 89, 0, 19), "line-of-sight": (95, 506, 194, 0)},
    }
    for name, s in summaries.items():
        assert set(s["perception"]) == {"line-of-sight", "annotated"}
        for mode, p in s["perception"].items():
            got = (p["named_objects_seen"], p["viewpoint_object_pairs"],
                   p["pairs_in_another_room"], p["viewpoints_seeing_nothing"])  # fmt: skip
            assert got == expected[name][mode]
            assert 0 <= p["rbd_wrong_room_rate"] <= 1 - p["rbd_success_rate"]
        assert s["perception"]["annotated"]["rbd_wrong_room_rate"] == 0
    assert summaries["house-II"]["perception"]["line-of-sight"]["rbd_wrong_room_rate"] > 0.1
