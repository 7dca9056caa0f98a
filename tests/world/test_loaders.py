"""The loader against the shared reference files, the alternative room source, and bad data.

`shared/data/houses/house-{I,II}.json` are the expected result of loading `raw/` (docs/design.md §1): the
loader must agree with them on every field the `House` model holds. Broken data is built by
copying `raw/` into tmp_path and changing one file; every error must be one line naming it,
and the CLI must turn it into exit status 2 without a traceback.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from gvdn.errors import ChecksumError, DataError, UnknownHouseError
from gvdn.world import HOUSE_SCANS, House, load_house
from gvdn.world.loaders import resolve_scan
from gvdn.world.rooms import CODE_TO_LABEL, safe_unpickle

from ..conftest import SHARED_HOUSES, copy_houses_raw

HOUSES = list(HOUSE_SCANS)
CONN_I = "connectivity/8194nk5LbLH_connectivity.json"
BBOX_I = "BBox/8194nk5LbLH_2393bffb53fe4205bcc67796c6fb76e3.json"
CVDN = "cvdn/house_region_to_panorama.json"
OBJPOS = "reverie/objpos.json"
MELE = "mele/scan_to_node_to_room.pkl"
SSTK = "sstk-metadata/matterport3d.csv"
CLASS_IMAGES = "matterport_region_classification/train_room_pano_image.txt"
CLASS_LABELS = "matterport_region_classification/train_room_pano_label.txt"
ABSENT_VP = "0123456789abcdef0123456789abcdef"


# Helpers ------------------------------------------------------------------------------------


def approx(value: float, decimals: int) -> Any:
    """The reference files round to `decimals` places: allow exactly that rounding."""
    return pytest.approx(value, abs=0.5 * 10**-decimals + 1e-9)


def copy_raw(data_dir: Path, tmp_path: Path) -> Path:
    """A private, writable copy of the raw layout (the two paper houses' files)."""
    return copy_houses_raw(data_dir, tmp_path / "raw")


def edit_json(path: Path, change: Callable[[Any], Any]) -> None:
    """Rewrite a JSON file through `change` (which may mutate in place or return new data)."""
    data = json.loads(path.read_text())
    new = change(data)
    path.write_text(json.dumps(data if new is None else new))


def make_asymmetric(data: list[dict[str, Any]]) -> tuple[str, str]:
    """Drop the back edge of the first included edge; return (from id, to id)."""
    for i, rec in enumerate(data):
        for j, linked in enumerate(rec["unobstructed"]):
            if rec["included"] and linked and data[j]["included"]:
                data[j]["unobstructed"][i] = False
                return rec["image_id"], data[j]["image_id"]
    raise AssertionError("no edge found")


def one_line(message: str) -> None:
    assert message and "\n" not in message.strip(), message


def expect_error(
    exc_type: type[Exception], root: Path, relative: str, *words: str, **kwargs: Any
) -> str:
    """load_house('house-I') must raise exc_type with a one-line message naming the file."""
    with pytest.raises(exc_type) as info:
        load_house("house-I", root, **kwargs)
    message = str(info.value)
    one_line(message)
    assert str(root / relative) in message
    for word in words:
        assert word in message
    return message


# Equality with the shared reference files -----------------------------------------------------


@pytest.fixture(scope="module", params=HOUSES)
def pair(request: pytest.FixtureRequest, data_dir: Path) -> tuple[House, dict[str, Any]]:
    """(loaded house, its reference JSON) for each real house."""
    expected = json.loads((SHARED_HOUSES / f"{request.param}.json").read_text())
    return load_house(request.param, data_dir), expected


def test_identity(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    assert (house.name, house.scan) == (ref["name"], ref["scan"])
    assert resolve_scan(house.name) == (house.name, house.scan)


def test_viewpoint_ids_in_connectivity_order(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    assert [vp.id for vp in house.viewpoints] == [v["id"] for v in ref["viewpoints"]]
    assert house.n_viewpoints == ref["stats"]["viewpoints"]


@pytest.mark.parametrize(
    ("field", "decimals"),
    [
        ("position", 5),
        ("camera_height_m", 5),
        ("floor_z", 4),
        ("floor", None),
        ("region", None),
        ("region_source", None),
        ("neighbors", None),
    ],
)
def test_viewpoint_field(
    pair: tuple[House, dict[str, Any]], field: str, decimals: int | None
) -> None:
    house, ref = pair
    for vp, expected in zip(house.viewpoints, ref["viewpoints"], strict=True):
        value = getattr(vp, field)
        if decimals is None:
            got = list(value) if isinstance(value, tuple) else value
            assert got == expected[field], (vp.id, field)
        elif isinstance(value, tuple):
            assert list(value) == [approx(x, decimals) for x in expected[field]], vp.id
        else:
            assert value == approx(expected[field], decimals), vp.id


def test_objects_visible(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    for v in ref["viewpoints"]:
        assert list(house.objects_visible[v["id"]]) == v["objects_visible"], v["id"]


def test_floors(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    assert house.n_floors == len(ref["floors"]) == ref["stats"]["floors"]
    for f, floor in enumerate(ref["floors"]):
        assert floor["id"] == f
        assert house.floor_heights_m[f] == approx(floor["floor_z_m"], 4)
        assert sum(vp.floor == f for vp in house.viewpoints) == floor["viewpoints"]


def test_room_ids_cover_every_matterport_region(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    assert [r.id for r in house.rooms] == [r["id"] for r in ref["regions"]]
    assert len(house.rooms) == ref["stats"]["regions_matterport"]


@pytest.mark.parametrize(
    "field", ["label", "label_code", "label_source", "floor", "viewpoints", "derived_viewpoints"]
)
def test_room_field(pair: tuple[House, dict[str, Any]], field: str) -> None:
    house, ref = pair
    for room, expected in zip(house.rooms, ref["regions"], strict=True):
        value = getattr(room, field)
        got = list(value) if isinstance(value, tuple) else value
        assert got == expected[field], (room.id, field)


def test_room_objects_and_centroids(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    for room, expected in zip(house.rooms, ref["regions"], strict=True):
        assert list(house.room_objects[room.id]) == expected["objects"], room.id
        if room.viewpoints:  # centroid = mean position of the official viewpoints
            points = [house.viewpoint(v).position for v in room.viewpoints]
            centroid = [sum(p[k] for p in points) / len(points) for k in range(3)]
            assert centroid == [approx(c, 4) for c in expected["centroid"]], room.id


def test_object_ids(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    assert [o.id for o in house.objects] == [o["id"] for o in ref["objects"]]
    assert [o.id for o in house.objects] == list(range(len(house.objects)))


@pytest.mark.parametrize(
    ("field", "decimals"),
    [
        ("category", None),
        ("position", 5),
        ("floor", None),
        ("region", None),
        ("region_method", None),
        ("listed_without_views", None),
    ],
)
def test_object_field(
    pair: tuple[House, dict[str, Any]], field: str, decimals: int | None
) -> None:
    house, ref = pair
    for obj, expected in zip(house.objects, ref["objects"], strict=True):
        value = getattr(obj, field)
        if decimals is not None:
            assert list(value) == [approx(x, decimals) for x in expected[field]], obj.id
        else:
            got = list(value) if isinstance(value, tuple) else value
            assert got == expected[field], (obj.id, field)


def test_object_views(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    for obj, expected in zip(house.objects, ref["objects"], strict=True):
        got = {
            vp: {"view_indices": list(v.view_indices), "bbox2d": [list(b) for b in v.boxes]}
            for vp, v in obj.views.items()
        }
        assert got == expected["views"], obj.id
        if obj.views:  # the largest-view rule picked the reference's viewpoint
            best = max(obj.views, key=lambda vp: obj.views[vp].largest_area())
            assert obj.region_method != "largest_view" or best == expected[
                "largest_view_viewpoint"
            ]


def test_categories(pair: tuple[House, dict[str, Any]]) -> None:
    house, ref = pair
    assert {c: list(ids) for c, ids in house.categories.items()} == ref["categories"]
    assert list(house.vocabulary) == sorted(ref["categories"])
    assert len(house.vocabulary) == ref["stats"]["categories"]


def test_region_method_counts_match_readme(pair: tuple[House, dict[str, Any]]) -> None:
    """Data README §5: 62/17/121 (house-I) and 64/31/179 (house-II) objects per rule."""
    house, _ = pair
    expected = {
        "house-I": {"largest_view": 62, "nearest_listed_viewpoint": 17, "nearest_viewpoint": 121},
        "house-II": {"largest_view": 64, "nearest_listed_viewpoint": 31, "nearest_viewpoint": 179},
    }[house.name]
    methods = [o.region_method for o in house.objects]
    assert {m: methods.count(m) for m in expected} == expected


def test_house_ii_derived_viewpoint(house_ii: House) -> None:
    """README §5: the one viewpoint without a region goes to the level-2 hallway (region 7)."""
    vp = house_ii.viewpoint("f1b191033043441987b8ebf1bb55002c")
    assert (vp.region, vp.region_source, vp.floor) == (7, "derived", 1)
    assert house_ii.rooms[7].derived_viewpoints == (vp.id,)
    assert sum(v.region_source == "derived" for v in house_ii.viewpoints) == 1


# Other scans and the alternative room source ---------------------------------------------------


def test_scan_id_loads_the_same_house(house_i: House, data_dir: Path, tmp_path: Path) -> None:
    copy = copy_raw(data_dir, tmp_path)
    assert load_house("8194nk5LbLH", copy) == house_i
    assert load_house("JF19kD82Mey", copy).name == "house-II"


def test_any_other_scan_loads_by_its_id(house_i: House, data_dir: Path, tmp_path: Path) -> None:
    """House-I's files relabelled as an unknown scan load under that id, with the same content."""
    old, new = "8194nk5LbLH", "ZZtestScan1"
    root = copy_raw(data_dir, tmp_path)
    (root / CONN_I).rename(root / f"connectivity/{new}_connectivity.json")
    for path in (root / "BBox").glob(f"{old}_*.json"):
        path.rename(path.with_name(path.name.replace(old, new)))
    for relative in (CVDN, OBJPOS):
        edit_json(root / relative, lambda d: d.__setitem__(new, d[old]))
    mele = safe_unpickle(root / MELE)
    mele[new] = mele[old]
    (root / MELE).write_bytes(pickle.dumps(mele))
    sstk = (root / SSTK).read_text().splitlines()
    row = next(line for line in sstk if line.startswith(f"{old},"))
    (root / SSTK).write_text("\n".join([*sstk, row.replace(old, new, 1)]) + "\n")

    house = load_house(new, root, verify=False)
    assert (house.name, house.scan) == (new, new)
    assert house == dataclasses.replace(house_i, name=new, scan=new)


@pytest.fixture(scope="module", params=HOUSES)
def p2r_pair(request: pytest.FixtureRequest, data_dir: Path) -> tuple[House, House, Path]:
    """(house from CVDN + label lists, house from panorama_to_region.txt, that file)."""
    scan = HOUSE_SCANS[request.param]
    path = SHARED_HOUSES / "derived" / f"{scan}_panorama_to_region.txt"
    alternative = load_house(request.param, data_dir, rooms=path)
    return load_house(request.param, data_dir), alternative, path


def test_panorama_to_region_gives_the_same_rooms(p2r_pair: tuple[House, House, Path]) -> None:
    official, alt, _ = p2r_pair
    assert [vp.region for vp in alt.viewpoints] == [vp.region for vp in official.viewpoints]
    assert [(r.viewpoints, r.derived_viewpoints) for r in alt.rooms] == [
        (r.viewpoints, r.derived_viewpoints) for r in official.rooms
    ]
    assert [(r.label, r.label_code, r.floor) for r in alt.rooms] == [
        (r.label, r.label_code, r.floor) for r in official.rooms
    ]
    assert alt.objects == official.objects


def test_panorama_to_region_is_the_only_difference(p2r_pair: tuple[House, House, Path]) -> None:
    """Apart from the recorded sources, the two room sources give the very same house."""
    official, alt, _ = p2r_pair
    source = {"cvdn": "panorama_to_region", "derived": "derived"}
    expected = dataclasses.replace(
        official,
        viewpoints=tuple(
            dataclasses.replace(vp, region_source=source[vp.region_source])
            for vp in official.viewpoints
        ),
        rooms=tuple(
            dataclasses.replace(r, label_source="panorama_to_region" if r.label else None)
            for r in official.rooms
        ),
    )
    assert alt == expected


def test_panorama_to_region_labels_come_from_codes(p2r_pair: tuple[House, House, Path]) -> None:
    _, alt, path = p2r_pair
    seen = set()
    for line in path.read_text().split("\n"):
        if not line.strip():
            continue
        _, vp, region, code = line.split()
        if int(region) < 0:
            assert alt.viewpoint(vp).region_source == "derived"
            continue
        room = alt.rooms[int(region)]
        assert room.label == CODE_TO_LABEL.get(code), (vp, code)
        assert room.label_code == (code if code in CODE_TO_LABEL else None)
        seen.add(int(region))
    assert seen == {r.id for r in alt.rooms if r.viewpoints}


def test_panorama_to_region_errors(data_dir: Path, tmp_path: Path) -> None:
    good = (SHARED_HOUSES / "derived" / "8194nk5LbLH_panorama_to_region.txt").read_text()
    absent = tmp_path / "absent.txt"
    absent.write_text(good + f"20 {ABSENT_VP} 3 k\n")
    short = tmp_path / "short.txt"
    short.write_text(good + "20 only-two\n")
    for path, words in [
        (absent, ("referenced but absent", ABSENT_VP)),
        (short, (":21:", "expected")),
        (tmp_path / "missing.txt", ("file not found",)),
    ]:
        with pytest.raises(DataError) as info:
            load_house("house-I", data_dir, rooms=path)
        one_line(str(info.value))
        assert str(path) in str(info.value)
        for word in words:
            assert word in str(info.value)


# Error cases ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "relative", [CONN_I, BBOX_I, OBJPOS, CVDN, MELE, SSTK, CLASS_IMAGES, CLASS_LABELS]
)
def test_missing_file(data_dir: Path, tmp_path: Path, relative: str) -> None:
    root = copy_raw(data_dir, tmp_path)
    (root / relative).unlink()
    expect_error(DataError, root, relative, "file not found")


def test_missing_data_directory_says_how_to_get_it(tmp_path: Path) -> None:
    with pytest.raises(DataError) as info:
        load_house("house-I", tmp_path / "nowhere")
    one_line(str(info.value))
    assert "gvdn data download" in str(info.value)


@pytest.mark.parametrize("relative", [CONN_I, BBOX_I, OBJPOS, CVDN])
@pytest.mark.parametrize("verify", [True, False])
def test_malformed_json(data_dir: Path, tmp_path: Path, relative: str, verify: bool) -> None:
    """Reported as malformed JSON (not as a checksum mismatch): the more useful message."""
    root = copy_raw(data_dir, tmp_path)
    path = root / relative
    path.write_text(path.read_text()[:-40])
    expect_error(DataError, root, relative, "malformed JSON", "line", verify=verify)


@pytest.mark.parametrize(
    ("relative", "content"),
    [
        (CONN_I, "{}"),
        (CONN_I, '[{"image_id": "x"}]'),
        (BBOX_I, '{"2393bffb53fe4205bcc67796c6fb76e3": []}'),
        (OBJPOS, '{"8194nk5LbLH": []}'),
        (OBJPOS, '{"8194nk5LbLH": {"0": null}}'),
        (CVDN, '{"8194nk5LbLH": ["a"]}'),
        (CVDN, "[]"),
    ],
)
def test_wrong_structure(data_dir: Path, tmp_path: Path, relative: str, content: str) -> None:
    root = copy_raw(data_dir, tmp_path)
    (root / relative).write_text(content)
    expect_error(DataError, root, relative, verify=False)


def test_structurally_bad_connectivity_record(data_dir: Path, tmp_path: Path) -> None:
    root = copy_raw(data_dir, tmp_path)
    edit_json(root / CONN_I, lambda d: d[0]["pose"].__setitem__(3, "east"))
    expect_error(DataError, root, CONN_I, "pose", verify=False)


def test_viewpoint_referenced_but_absent(data_dir: Path, tmp_path: Path) -> None:
    root = copy_raw(data_dir, tmp_path)
    edit_json(root / CVDN, lambda d: d["8194nk5LbLH"]["0"].append(ABSENT_VP))
    expect_error(DataError, root, CVDN, "referenced but absent", ABSENT_VP, verify=False)
    # with verification on, the edited file is caught by its digest first
    expect_error(ChecksumError, root, CVDN, "sha256 mismatch")


def test_viewpoint_renamed_in_connectivity(data_dir: Path, tmp_path: Path) -> None:
    """A region file naming a viewpoint the graph no longer has is caught, not skipped."""
    root = copy_raw(data_dir, tmp_path)
    edit_json(root / CONN_I, lambda d: d[0].__setitem__("image_id", ABSENT_VP))
    expect_error(DataError, root, CVDN, "referenced but absent", verify=False)


def test_asymmetric_edge(data_dir: Path, tmp_path: Path) -> None:
    root = copy_raw(data_dir, tmp_path)
    data = json.loads((root / CONN_I).read_text())
    a, b = make_asymmetric(data)
    (root / CONN_I).write_text(json.dumps(data))
    expect_error(DataError, root, CONN_I, "asymmetric edge", a, b, verify=False)
    expect_error(ChecksumError, root, CONN_I, "sha256 mismatch")


@pytest.mark.parametrize("name", ["house-III", "house-i", "", "not a scan", "8194nk5LbLH/.."])
def test_unknown_house_name(data_dir: Path, name: str) -> None:
    with pytest.raises(UnknownHouseError) as info:
        load_house(name, data_dir)
    one_line(str(info.value))
    assert repr(name) in str(info.value) and "house-I" in str(info.value)


def test_sha256_mismatch(data_dir: Path, tmp_path: Path) -> None:
    """Valid JSON with one changed digit: only the digest can tell, and it does."""
    root = copy_raw(data_dir, tmp_path)
    path = root / BBOX_I
    text = path.read_text()
    i = next(k for k, ch in enumerate(text) if ch.isdigit() and ch != "9" and k > 60)
    path.write_text(text[:i] + str(int(text[i]) + 1) + text[i + 1 :])
    json.loads(path.read_text())  # still well-formed
    expect_error(ChecksumError, root, BBOX_I, "sha256 mismatch", "expected", "got")
    assert load_house("house-I", root, verify=False).n_viewpoints == 20


def test_sha256_mismatch_of_the_pickle(data_dir: Path, tmp_path: Path) -> None:
    root = copy_raw(data_dir, tmp_path)
    (root / MELE).write_bytes(pickle.dumps({"8194nk5LbLH": {}}))
    expect_error(ChecksumError, root, MELE, "sha256 mismatch")


# The CLI on bad data ------------------------------------------------------------------------


def run_houses(*args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "GVDN_DATA_DIR"}
    return subprocess.run(
        [sys.executable, "-m", "gvdn", "houses", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def _missing(root: Path) -> tuple[str, list[str]]:
    (root / CONN_I).unlink()
    return CONN_I, []


def _malformed(root: Path) -> tuple[str, list[str]]:
    (root / OBJPOS).write_text('{"8194nk5LbLH": {')
    return OBJPOS, []


def _absent(root: Path) -> tuple[str, list[str]]:
    edit_json(root / CVDN, lambda d: d["JF19kD82Mey"]["0"].append(ABSENT_VP))
    return CVDN, ["--no-verify"]


def _asymmetric(root: Path) -> tuple[str, list[str]]:
    data = json.loads((root / CONN_I).read_text())
    make_asymmetric(data)
    (root / CONN_I).write_text(json.dumps(data))
    return CONN_I, ["--no-verify"]


def _checksum(root: Path) -> tuple[str, list[str]]:
    (root / SSTK).write_text((root / SSTK).read_text() + "\n")
    return SSTK, []


@pytest.mark.parametrize(
    ("breaker", "words"),
    [
        (_missing, "file not found"),
        (_malformed, "malformed JSON"),
        (_absent, "referenced but absent"),
        (_asymmetric, "asymmetric edge"),
        (_checksum, "sha256 mismatch"),
    ],
)
def test_cli_bad_data_is_one_line_and_exit_2(
    data_dir: Path,
    tmp_path: Path,
    breaker: Callable[[Path], tuple[str, list[str]]],
    words: str,
) -> None:
    root = copy_raw(data_dir, tmp_path)
    relative, extra = breaker(root)
    done = run_houses("--data-dir", str(root), *extra)
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("gvdn houses: error: ")
    assert str(root / relative) in lines[0] and words in lines[0]


def test_cli_unknown_house(data_dir: Path) -> None:
    done = run_houses("--data-dir", str(data_dir), "--house", "house-III")
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "gvdn houses: error: unknown house 'house-III': use house-I, house-II or an "
        "11-character Matterport scan id"
    ]


def test_cli_missing_data_directory(tmp_path: Path) -> None:
    done = run_houses("--data-dir", str(tmp_path / "nowhere"))
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1 and "Traceback" not in done.stderr


def test_positions_are_camera_centres(house_i: House, data_dir: Path) -> None:
    """docs/design.md §1: position = (pose[3], pose[7], pose[11]); floor_z = z − height."""
    records = {r["image_id"]: r for r in json.loads((data_dir / CONN_I).read_text())}
    for vp in house_i.viewpoints:
        pose = records[vp.id]["pose"]
        assert vp.position == (pose[3], pose[7], pose[11])
        assert math.isclose(vp.floor_z, pose[11] - records[vp.id]["height"])


# Non-finite numbers and cycles with verification off (issue 30, row 8) ------------------------


def _set_first(field: str, value: float) -> Callable[[Any], None]:
    def change(data: Any) -> None:
        if field == "pose":
            data[0]["pose"][3] = value
        else:
            data[0][field] = value

    return change


@pytest.mark.parametrize("field", ["pose", "height"])
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_nan_or_inf_in_connectivity_names_file_and_field(data_dir: Path, tmp_path: Path,
                                                         field: str, value: float) -> None:  # fmt: skip
    root = copy_raw(data_dir, tmp_path)
    edit_json(root / CONN_I, _set_first(field, value))
    expect_error(DataError, root, CONN_I, "record 0", field, "NaN or infinite", verify=False)


def test_nan_in_an_object_centre_names_file_and_object(data_dir: Path, tmp_path: Path) -> None:
    root = copy_raw(data_dir, tmp_path)

    def change(data: Any) -> None:
        key = next(iter(data["8194nk5LbLH"]))
        data["8194nk5LbLH"][key][2] = math.nan

    edit_json(root / OBJPOS, change)
    expect_error(DataError, root, OBJPOS, "object", "NaN or infinite", verify=False)


def test_a_cycle_in_the_pickled_labels_is_one_line(data_dir: Path, tmp_path: Path) -> None:
    import pickle

    root = copy_raw(data_dir, tmp_path)
    path = root / "mele/scan_to_node_to_room.pkl"
    data = pickle.loads(path.read_bytes())
    data["8194nk5LbLH"]["loop"] = data  # the scan's map holds the whole file
    path.write_bytes(pickle.dumps(data))
    expect_error(DataError, root, "mele/scan_to_node_to_room.pkl", verify=False)
