"""All 90 Matterport3D scans (docs/design.md §9): `gvdn houses --all --json` against counts computed
here, independently, from the raw files (plain json/csv, no loader code), and the bad-input
rules of issue 11 (unknown scan, scans without room labels, missing files).

The all-scan tests need ``shared/data/matterport/raw`` (`requires_all_scans`); they take
about 10 s together (one `gvdn houses --all --json` run and the independent counts). The
rest build their cases from the paper houses' files and run on either data layout.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import pickle
import subprocess
import sys
from collections import Counter, deque
from pathlib import Path
from typing import Any

import pytest

from gvdn.cli import houses_cmd
from gvdn.errors import ConfigError, DataError, UnknownHouseError
from gvdn.world import House, load_house
from gvdn.world.house import N_VIEWS
from gvdn.world.loaders import all_scans, load_houses, scan_splits
from gvdn.world.procedural import PlacedObject, build_house
from gvdn.world.rooms import safe_unpickle
from gvdn.world.house_stats import house_summary
from gvdn.world.task import choose_targets

from ..conftest import SHARED_MATTERPORT, copy_houses_raw, requires_all_scans

UNLABELLED = ("dhjEzFoUFzH", "gYvKGZ5eRqb", "gZ6f7yhEvPG", "gxdoqLR6rwA", "pLe4wQe7qrG")
"""the five scans without public room labels (data README, shared/data/matterport)"""
HALF_LEVELS = {"cV4RVeZvu5T": 3, "gTV8FGcVJC9": 5, "gxdoqLR6rwA": 2}
"""sstk writes 2.5, 4.5 and 1.5 levels for these: a half level counts as a level"""
TARGET_COUNTS = {4: 84, 3: 1, 2: 3, 1: 2}
"""scans per number of targets the docs/design.md §3 rule gives (docs/data.md)"""
NEW_SCAN = "ZZtestScan1"


def gvdn(*args: str, data_dir: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "GVDN_DATA_DIR"}
    if data_dir is not None:
        env["GVDN_DATA_DIR"] = str(data_dir)
    return subprocess.run(
        [sys.executable, "-m", "gvdn", *args], capture_output=True, text=True, env=env, timeout=300
    )


# Independent counts from the raw files ---------------------------------------------------------


def independent_counts(root: Path) -> dict[str, dict[str, Any]]:
    """Per scan, straight from the files: what `gvdn houses` must report."""
    scans = (root / "connectivity/scans.txt").read_text().split()
    objpos = json.loads((root / "reverie/objpos.json").read_text())
    cvdn = json.loads((root / "cvdn/house_region_to_panorama.json").read_text())
    with (root / "sstk-metadata/matterport3d.csv").open() as f:
        sstk = {row["id"]: row for row in csv.DictReader(f)}
    labelled = labelled_viewpoints(root)
    out = {}
    for scan in scans:
        records = json.loads((root / f"connectivity/{scan}_connectivity.json").read_text())
        included = [i for i, r in enumerate(records) if r["included"]]
        ids = [records[i]["image_id"] for i in included]
        graph = {
            records[i]["image_id"]: [
                records[j]["image_id"] for j in included if j != i and records[i]["unobstructed"][j]
            ]
            for i in included
        }
        names: dict[str, str] = {}
        seen: set[str] = set()
        for vp in ids:
            boxes = json.loads((root / f"BBox/{scan}_{vp}.json").read_text())[vp]
            for oid, entry in boxes.items():
                names.setdefault(oid, entry["name"].replace("#", " "))
                if entry["visible_pos"]:
                    seen.add(oid)
        region_of = {
            vp: int(region) for region, vps in cvdn[scan].items() for vp in vps if vp in graph
        }
        n_rooms = max([int(sstk[scan]["nregions"]), *[r + 1 for r in region_of.values()]])
        named = {region_of[vp] for vp in region_of if (scan, vp) in labelled}
        instances = Counter(names.values())
        out[scan] = {
            "viewpoints": len(ids),
            "objects": len(objpos[scan]),
            "objects_with_views": len(seen),
            "categories": len(instances),
            "single_instance": {c for c, n in instances.items() if n == 1},
            "rooms": n_rooms,
            "unnamed_rooms": n_rooms - len(named),
            "region_of": region_of,
            "ids": ids,
            "split": sstk[scan]["split"],
            "max_floors": math.ceil(float(sstk[scan]["nlevels"])),
            "diameter": max(max(bfs(graph, vp).values()) for vp in ids),
            "ranking": ranking(root, scan, ids),
        }
    return out


def labelled_viewpoints(root: Path) -> set[tuple[str, str]]:
    """(scan, viewpoint) pairs some public source labels: the class lists (classes 1..12)
    and mele (every label but "no label")."""
    out = set()
    for part in ("train", "test"):
        folder = root / "matterport_region_classification"
        images = (folder / f"{part}_room_pano_image.txt").read_text().split()
        classes = (folder / f"{part}_room_pano_label.txt").read_text().split()
        for image, label in zip(images, classes, strict=True):
            assert 1 <= int(label) <= 12
            scan, name = image.split("/")[-2:]
            out.add((scan, name.rsplit(".", 1)[0]))
    mele = safe_unpickle(root / "mele/scan_to_node_to_room.pkl")  # never pickle.load
    for scan, nodes in mele.items():
        if scan != "all":
            out |= {(scan, vp) for vp, label in nodes.items() if label != "no label"}
    return out


def bfs(graph: dict[str, list[str]], start: str) -> dict[str, int]:
    hops, queue = {start: 0}, deque([start])
    while queue:
        vp = queue.popleft()
        for n in graph[vp]:
            if n not in hops:
                hops[n] = hops[vp] + 1
                queue.append(n)
    return hops


def ranking(root: Path, scan: str, ids: list[str]) -> dict[str, tuple[int, int]]:
    """Category → (views whose box holds the image centre, largest box area): the rule's key."""
    centred: Counter[str] = Counter()
    largest: dict[str, int] = {}
    for vp in ids:
        boxes = json.loads((root / f"BBox/{scan}_{vp}.json").read_text())[vp]
        for entry in boxes.values():
            name = entry["name"].replace("#", " ")
            for x, y, w, h in entry["bbox2d"]:
                centred[name] += x <= 320 <= x + w and y <= 240 <= y + h
                largest[name] = max(largest.get(name, 0), w * h)
    return {c: (centred[c], largest[c]) for c in largest}


@pytest.fixture(scope="module")
def expected(data_dir: Path) -> dict[str, dict[str, Any]]:
    return independent_counts(data_dir)


@pytest.fixture(scope="module")
def listed(data_dir: Path) -> tuple[dict[str, dict[str, Any]], str]:
    """`gvdn houses --all --json` by scan, and its stderr."""
    done = gvdn("houses", "--all", "--json", data_dir=data_dir)
    assert done.returncode == 0, done.stderr
    document = json.loads(done.stdout)
    assert set(document) == {"houses"}
    return {h["scan"]: h for h in document["houses"]}, done.stderr


@requires_all_scans
def test_every_scan_is_listed_once(listed: tuple[dict, str], expected: dict) -> None:
    houses, _ = listed
    assert list(houses) == sorted(expected) == list(all_scans())
    assert len(houses) == 90
    assert houses["8194nk5LbLH"]["name"] == "house-I"
    assert houses["JF19kD82Mey"]["name"] == "house-II"
    others = [h for scan, h in houses.items() if scan not in ("8194nk5LbLH", "JF19kD82Mey")]
    assert all(h["name"] == h["scan"] for h in others)


@requires_all_scans
@pytest.mark.parametrize(
    "key", ["viewpoints", "objects", "objects_with_views", "categories", "split", "unnamed_rooms",
            "diameter"],
)  # fmt: skip
def test_counts_match_the_raw_files(listed: tuple[dict, str], expected: dict, key: str) -> None:
    houses, _ = listed
    got = {scan: h[key] for scan, h in houses.items()}
    assert got == {scan: e[key] for scan, e in expected.items()}


@requires_all_scans
def test_rooms_match_the_raw_files(listed: tuple[dict, str], expected: dict) -> None:
    """Room ids 0..N-1; each holds its official viewpoints; together they partition the
    included viewpoints (those CVDN leaves out are placed by the derivation rule)."""
    houses, _ = listed
    for scan, h in houses.items():
        e = expected[scan]
        rooms = h["rooms"]
        assert [r["id"] for r in rooms] == list(range(e["rooms"])), scan
        listed_vps = [vp for r in rooms for vp in r["viewpoints"]]
        assert sorted(listed_vps) == sorted(e["ids"]), scan
        for r in rooms:
            official = {vp for vp, region in e["region_of"].items() if region == r["id"]}
            assert official <= set(r["viewpoints"]), (scan, r["id"])
            assert r["name"] == (r["label"] or f"region {r['id']}")
        assert sum(r["label"] is None for r in rooms) == h["unnamed_rooms"]


@requires_all_scans
def test_floors_within_the_level_count(listed: tuple[dict, str], expected: dict) -> None:
    houses, _ = listed
    for scan, h in houses.items():
        assert 1 <= h["floors"] <= expected[scan]["max_floors"], scan
        assert sum(h["viewpoints_per_floor"]) == h["viewpoints"]
        assert all(n > 0 for n in h["viewpoints_per_floor"]), scan
    for scan, floors in HALF_LEVELS.items():
        assert houses[scan]["floors"] == floors


@requires_all_scans
def test_split_counts(listed: tuple[dict, str]) -> None:
    houses, _ = listed
    assert Counter(h["split"] for h in houses.values()) == {"train": 61, "val": 11, "test": 18}


@requires_all_scans
def test_targets_follow_the_rule_on_every_scan(listed: tuple[dict, str], expected: dict) -> None:
    """Single-instance categories, reachable from >= 10 % of the poses, in the rule's order."""
    houses, _ = listed
    counts = Counter(len(h["targets"]) for h in houses.values())
    assert counts == TARGET_COUNTS
    for scan, h in houses.items():
        e = expected[scan]
        chosen = [t["category"] for t in h["targets"]]
        assert chosen and set(chosen) <= e["single_instance"], scan
        keys = [e["ranking"][c] for c in chosen]
        assert keys == sorted(keys, key=lambda k: (-k[0], -k[1])), scan
        for t in h["targets"]:
            assert t["start_poses"] >= 0.1 * N_VIEWS * h["viewpoints"], (scan, t)
            # the views whose box holds the image centre, else the one largest-box view
            assert t["target_poses"] == max(1, e["ranking"][t["category"]][0]), (scan, t)
            assert 1 <= t["mean_optimal_distance"] <= 15
        assert "no_targets" not in h


@requires_all_scans
def test_unlabelled_scans_have_region_names_and_a_notice(
    listed: tuple[dict, str], expected: dict
) -> None:
    houses, stderr = listed
    for scan in UNLABELLED:
        rooms = houses[scan]["rooms"]
        assert houses[scan]["unnamed_rooms"] == len(rooms) == expected[scan]["rooms"]
        assert [r["name"] for r in rooms] == [f"region {i}" for i in range(len(rooms))]
    notices = [line for line in stderr.splitlines() if "no room labels" in line]
    assert len(notices) == 5 and len(stderr.splitlines()) == 5
    assert all(any(scan in line for line in notices) for scan in UNLABELLED)
    labelled = [s for s in houses if s not in UNLABELLED]
    assert all(houses[s]["unnamed_rooms"] < len(houses[s]["rooms"]) for s in labelled)


@requires_all_scans
def test_text_listing_has_one_line_per_scan(listed: tuple[dict, str]) -> None:
    """The text of `gvdn houses --all`, formatted from the same summaries (no second run)."""
    houses, _ = listed
    lines = houses_cmd._table(list(houses.values())).splitlines()
    assert len(lines) == 1 + 90 + 1
    assert lines[0].split()[:3] == ["scan", "name", "split"]
    assert lines[-1] == "90 houses; targets: 84 with 4, 1 with 3, 3 with 2, 2 with 1"
    assert any(line.startswith("8194nk5LbLH house-I  val") for line in lines)
    assert [line.split()[0] for line in lines[1:-1]] == list(houses)


@requires_all_scans
def test_load_houses_equals_load_house(data_dir: Path) -> None:
    scans = ["8194nk5LbLH", "JF19kD82Mey", "gxdoqLR6rwA", "cV4RVeZvu5T", "2t7WUuJeko7"]
    assert load_houses(scans, data_dir) == [load_house(s, data_dir) for s in scans]


@requires_all_scans
def test_test_split_labels_come_from_the_test_lists(data_dir: Path, tmp_path: Path) -> None:
    house = load_house("2t7WUuJeko7", data_dir)
    assert house.split == "test"
    sources = {r.label_source for r in house.rooms if r.label}
    assert sources == {"matterport_region_classification"}
    # the test lists are part of the layout once a scan needs them
    root = tmp_path / "raw"
    copy_houses_raw(data_dir, root)
    for relative in ["connectivity/2t7WUuJeko7_connectivity.json"] + [
        p.relative_to(data_dir).as_posix() for p in (data_dir / "BBox").glob("2t7WUuJeko7_*")
    ]:
        (root / relative).write_bytes((data_dir / relative).read_bytes())
    (root / "matterport_region_classification/test_room_pano_label.txt").unlink()
    with pytest.raises(DataError, match=r"test_room_pano_label\.txt: file not found"):
        load_house("2t7WUuJeko7", root)
    assert load_house("house-I", root).name == "house-I"  # never reads them


def test_scan_splits_and_the_manifest(data_dir: Path) -> None:
    splits = scan_splits(data_dir)
    assert len(splits) == 90 and set(splits) == set(all_scans())
    assert (splits["8194nk5LbLH"], splits["JF19kD82Mey"]) == ("val", "train")
    assert load_house("house-II", data_dir).split == "train"
    assert (SHARED_MATTERPORT / "README.md").is_file()


# Bad input -----------------------------------------------------------------------------------


def test_unknown_scan_is_one_line_naming_it(data_dir: Path) -> None:
    with pytest.raises(UnknownHouseError) as info:
        load_house("ZZZZZZZZZZZ", data_dir)
    assert "'ZZZZZZZZZZZ'" in str(info.value) and "\n" not in str(info.value)
    done = gvdn("houses", "--house", "ZZZZZZZZZZZ", "--data-dir", str(data_dir))
    assert done.returncode == 2 and done.stdout == ""
    (line,) = done.stderr.splitlines()
    assert line.startswith("gvdn houses: error: unknown scan 'ZZZZZZZZZZZ': not one of the 90")


def test_a_scan_missing_from_the_data_directory_names_its_file(
    data_dir: Path, tmp_path: Path
) -> None:
    """One of the 90 scans, but the data directory holds only the paper houses."""
    root = copy_houses_raw(data_dir, tmp_path / "raw")
    done = gvdn("houses", "--house", "x8F5xyUWy9e", "--data-dir", str(root))
    assert done.returncode == 2
    (line,) = done.stderr.splitlines()
    assert str(root / "connectivity/x8F5xyUWy9e_connectivity.json") in line
    assert "file not found" in line and "a scan of r2r-val-unseen: `gvdn data download --all`" in line
    assert "`--house x8F5xyUWy9e` fetches this one" in line  # the set's 11 scans in one command


def test_all_and_house_are_exclusive(data_dir: Path) -> None:
    done = gvdn("houses", "--all", "--house", "house-I", "--data-dir", str(data_dir))
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1


@pytest.fixture
def unlabelled_root(data_dir: Path, tmp_path: Path) -> Path:
    """House-I's files relabelled as a new scan that no label source lists."""
    old = "8194nk5LbLH"
    root = copy_houses_raw(data_dir, tmp_path / "raw")
    conn = root / f"connectivity/{old}_connectivity.json"
    conn.rename(root / f"connectivity/{NEW_SCAN}_connectivity.json")
    for path in (root / "BBox").glob(f"{old}_*.json"):
        path.rename(path.with_name(path.name.replace(old, NEW_SCAN)))
    for relative in ("cvdn/house_region_to_panorama.json", "reverie/objpos.json"):
        data = json.loads((root / relative).read_text())
        data[NEW_SCAN] = data[old]
        (root / relative).write_text(json.dumps(data))
    sstk = root / "sstk-metadata/matterport3d.csv"
    rows = sstk.read_text().splitlines()
    row = next(line for line in rows if line.startswith(f"{old},"))
    sstk.write_text("\n".join([*rows, row.replace(old, NEW_SCAN, 1)]) + "\n")
    mele = root / "mele/scan_to_node_to_room.pkl"
    assert NEW_SCAN not in safe_unpickle(mele)
    mele.write_bytes(pickle.dumps(safe_unpickle(mele)))  # unchanged content, fresh file
    for part in ("image", "label"):  # the fallback layout lacks the test lists: empty ones
        test_list = root / f"matterport_region_classification/test_room_pano_{part}.txt"
        if not test_list.exists():
            test_list.write_text("")
    return root


def test_a_scan_without_labels_gets_region_names_and_a_warning(
    unlabelled_root: Path, house_i: House, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="gvdn.world.loaders"):
        house = load_house(NEW_SCAN, unlabelled_root, verify=False)
    (record,) = caplog.records
    assert NEW_SCAN in record.getMessage() and "no room labels" in record.getMessage()
    assert "'region 0' .. 'region 7'" in record.getMessage()
    assert [r.label for r in house.rooms] == [None] * 8
    assert [r.name for r in house.rooms] == [f"region {i}" for i in range(8)]
    assert [r.all_viewpoints for r in house.rooms] == [r.all_viewpoints for r in house_i.rooms]
    assert house.objects == house_i.objects
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="gvdn.world.loaders"):
        load_house("house-II", unlabelled_root, verify=False)
    assert caplog.records == []  # labelled houses say nothing


def test_cli_prints_the_notice_on_stderr(unlabelled_root: Path) -> None:
    done = gvdn("houses", "--house", NEW_SCAN, "--no-verify", "--json", "--data-dir",
                str(unlabelled_root))  # fmt: skip
    assert done.returncode == 0, done.stderr
    (line,) = done.stderr.splitlines()
    assert line.startswith("WARNING gvdn.world.loaders: scan ZZtestScan1 has no room labels")
    (house,) = json.loads(done.stdout)["houses"]
    assert house["unnamed_rooms"] == len(house["rooms"]) == 8
    assert house["rooms"][3]["name"] == "region 3" and house["rooms"][3]["label"] is None


# Targets: the rule says why when it finds nothing ------------------------------------------------


def _two_room_house(objects: list[PlacedObject], edges: list[tuple[int, int]]) -> House:
    positions = [(1.0, 1.0, 1.5), (3.0, 1.0, 1.5), (5.0, 1.0, 1.5), (9.0, 1.0, 1.5)]
    return build_house(
        "no-target", positions, [0, 0, 1, 1], edges, ["kitchen", "hall"], objects, set()
    )


def test_no_single_instance_category_is_one_line() -> None:
    chairs = [PlacedObject("chair", 0, (2.0, 2.0, 0.5)), PlacedObject("chair", 1, (4.0, 2.0, 0.5))]
    house = _two_room_house(chairs, [(0, 1), (1, 2), (2, 3)])
    with pytest.raises(ConfigError) as info:
        choose_targets(house)
    message = str(info.value)
    assert "\n" not in message and "no single-instance category" in message
    assert "task.targets" in message
    summary = house_summary(house)
    assert summary["targets"] == [] and summary["mean_optimal_distance"] is None
    assert summary["no_targets"] == message


def test_an_unreachable_target_is_one_line() -> None:
    """A clock seen only from a viewpoint without neighbours: nothing can reach it."""
    house = _two_room_house([PlacedObject("clock", 1, (9.5, 1.0, 1.5), 0.3)], [(0, 1), (1, 2)])
    assert house.categories == {"clock": (0,)}
    with pytest.raises(ConfigError) as info:
        choose_targets(house)
    message = str(info.value)
    assert "none of its 1 single-instance categories" in message and "'clock'" in message
    assert "10%" in message
    chosen = choose_targets(house, categories=["clock"])  # given targets still work
    assert [t.category for t in chosen] == ["clock"]
