"""Build a `House` from the standard public files (the layout of ``shared/data/houses/raw``).

Files read, relative to the data directory:

* ``connectivity/<scan>_connectivity.json`` — MatterSim graph (poses, ``included``,
  ``unobstructed``, ``visible``, ``height``);
* ``BBox/<scan>_<viewpoint>.json`` — REVERIE per-view object boxes;
* ``reverie/objpos.json`` — every Matterport object id with its centre;
* ``cvdn/house_region_to_panorama.json`` — region of each viewpoint (or a Matterport
  ``panorama_to_region.txt`` given as ``rooms=``);
* ``matterport_region_classification/{train,test}_room_pano_{image,label}.txt`` and
  ``mele/scan_to_node_to_room.pkl`` — region labels (85 of the 90 scans; the other five get
  rooms named ``region <id>`` and a logged warning);
* ``sstk-metadata/matterport3d.csv`` — level and region counts, and the scan's split.

Derived fields follow the data README §5 exactly; `gvdn.world.derive` holds those rules.
`load_houses` loads many scans (all 90 by default) reading the shared files once.
"""

from __future__ import annotations

import csv
import logging
import math
import re
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from gvdn.errors import DataError, UnknownHouseError
from gvdn.world import derive
from gvdn.world.data import manifest_scans, resolve_data_dir
from gvdn.world.files import parse_json, read_bytes, read_text, verify_file
from gvdn.world.house import N_VIEWS, House, HouseObject, ObjectViews, Room, Viewpoint
from gvdn.world.house_sets import house_sets
from gvdn.world.rooms import (
    CODE_TO_LABEL,
    LABEL_TO_CODE,
    NO_LABEL,
    cvdn_regions,
    mele_labels,
    read_classification_index,
    read_panorama_to_region,
    safe_unpickle,
)

log = logging.getLogger(__name__)

HOUSE_SCANS: dict[str, str] = {"house-I": "8194nk5LbLH", "house-II": "JF19kD82Mey"}
"""The paper's two houses by name."""
SCAN_NAMES: dict[str, str] = {scan: name for name, scan in HOUSE_SCANS.items()}
_SCAN_ID = re.compile(r"^[A-Za-z0-9]{11}$")

CONNECTIVITY = "connectivity/{scan}_connectivity.json"
BBOX = "BBox/{scan}_{viewpoint}.json"
OBJPOS = "reverie/objpos.json"
CVDN_REGIONS = "cvdn/house_region_to_panorama.json"
CLASS_IMAGES = "matterport_region_classification/train_room_pano_image.txt"
CLASS_LABELS = "matterport_region_classification/train_room_pano_label.txt"
TEST_CLASS_IMAGES = "matterport_region_classification/test_room_pano_image.txt"
TEST_CLASS_LABELS = "matterport_region_classification/test_room_pano_label.txt"
MELE = "mele/scan_to_node_to_room.pkl"
SSTK = "sstk-metadata/matterport3d.csv"


def resolve_scan(name: str) -> tuple[str, str]:
    """Return (house name, scan id) for ``house-I``, ``house-II`` or any 11-character scan id."""
    if name in HOUSE_SCANS:
        return name, HOUSE_SCANS[name]
    if name in SCAN_NAMES:
        return SCAN_NAMES[name], name
    if _SCAN_ID.match(name):
        return name, name
    known = ", ".join(HOUSE_SCANS)
    raise UnknownHouseError(
        f"unknown house {name!r}: use {known} or an 11-character Matterport scan id"
    )


def all_scans() -> tuple[str, ...]:
    """The 90 Matterport3D scan ids (those the packaged manifest has files for), sorted."""
    return manifest_scans()


def load_house(
    name: str,
    data_dir: str | Path | None = None,
    *,
    rooms: str | Path | None = None,
    verify: bool = True,
) -> House:
    """Load a house from the public files.

    Args:
        name: ``house-I``, ``house-II`` or a Matterport scan id.
        data_dir: the data directory; default ``--data-dir`` / ``GVDN_DATA_DIR`` / user cache.
        rooms: a Matterport ``panorama_to_region.txt`` to take rooms from instead of CVDN.
        verify: check every file listed in the manifest against its sha256.

    Raises:
        DataError: a file is missing, malformed or inconsistent (the message names it).
        UnknownHouseError: the name is neither a known house nor a scan id, or the scan is
            neither one of the 90 Matterport3D scans nor present in the data directory.
    """
    return _load(name, _Reader(_data_root(data_dir), verify), rooms)


def load_houses(
    names: Iterable[str] | None = None,
    data_dir: str | Path | None = None,
    *,
    verify: bool = True,
    on_error: Callable[[str, Exception], None] | None = None,
) -> list[House]:
    """Load several houses (None = all 90 scans), parsing the files they share only once.

    The result is exactly what `load_house` gives for each name. The shared files
    (``objpos.json``, the CVDN regions, the label lists, the metadata) are read, verified
    and parsed once for all houses instead of once per house.

    Args:
        on_error: called as ``on_error(name, error)`` for a house that fails with a
            `DataError`, which is then left out; by default the error is raised.
    """
    reader = _Reader(_data_root(data_dir), verify)
    out = []
    for name in all_scans() if names is None else names:
        try:
            out.append(_load(name, reader, None))
        except DataError as exc:
            if on_error is None:
                raise
            on_error(name, exc)
    return out


def scan_splits(data_dir: str | Path | None = None, *, verify: bool = True) -> dict[str, str]:
    """Scan id → Matterport split (``train`` / ``val`` / ``test``) from the sstk metadata."""
    reader = _Reader(_data_root(data_dir), verify)
    return {scan: row["split"] for scan, row in reader.sstk().items()}


def _data_root(data_dir: str | Path | None) -> Path:
    root = resolve_data_dir(data_dir)
    if not root.is_dir():
        raise DataError(
            f"{root}: data directory not found (run `gvdn data download`, or pass --data-dir "
            "or set GVDN_DATA_DIR)"
        )
    return root


def _load(name: str, reader: _Reader, rooms: str | Path | None) -> House:
    house_name, scan = resolve_scan(name)
    conn_relative = CONNECTIVITY.format(scan=scan)
    if scan not in all_scans() and not (reader.root / conn_relative).exists():
        raise UnknownHouseError(
            f"unknown scan {scan!r}: not one of the {len(all_scans())} Matterport3D scans "
            f"(`gvdn houses --all` lists them), and {reader.root / conn_relative} does not exist"
        )
    conn = _read_connectivity(reader, scan)
    ids = [r["image_id"] for r in conn["records"]]
    positions = {r["image_id"]: _position(r) for r in conn["records"]}
    heights = {r["image_id"]: float(r["height"]) for r in conn["records"]}
    floor_z = {vp: positions[vp][2] - heights[vp] for vp in ids}
    n_levels, n_regions, split = _scan_metadata(reader, scan)
    floor_of, floor_heights = derive.floors(floor_z, ids, n_levels)

    if rooms is None:
        official = reader.regions_cvdn(scan, conn["all_ids"])
        labels, label_source = reader.labels(scan)
        source = "cvdn"
    else:
        p2r = read_panorama_to_region(Path(rooms))
        _check_known(Path(rooms), p2r, conn["all_ids"])
        official = {vp: reg for vp, (reg, _) in p2r.items() if reg >= 0}
        labels = {
            vp: CODE_TO_LABEL.get(code, NO_LABEL) for vp, (reg, code) in p2r.items() if reg >= 0
        }
        label_source = "panorama_to_region"
        source = "panorama_to_region"
    official = {vp: r for vp, r in official.items() if vp in positions}
    region_of, region_source = derive.viewpoint_regions(
        ids, official, conn["neighbors"], positions, floor_of, source
    )
    n_regions = max([n_regions, *[r + 1 for r in region_of.values()]])
    if label_source is None:
        names = "'region 0'" if n_regions == 1 else f"'region 0' .. 'region {n_regions - 1}'"
        log.warning("scan %s has no room labels in any public source: rooms named %s", scan, names)

    viewpoints = tuple(
        Viewpoint(
            id=vp,
            position=positions[vp],
            camera_height_m=heights[vp],
            floor_z=floor_z[vp],
            floor=floor_of[vp],
            region=region_of[vp],
            region_source=region_source[vp],
            neighbors=conn["neighbors"][vp],
            line_of_sight=conn["line_of_sight"][vp],
        )
        for vp in ids
    )
    room_list = _rooms(viewpoints, n_regions, labels, label_source, official)
    objects = _objects(reader, scan, viewpoints, floor_heights)
    return House(
        name=house_name,
        scan=scan,
        viewpoints=viewpoints,
        rooms=room_list,
        objects=objects,
        floor_heights_m=floor_heights,
        split=split,
    )


class _Reader:
    """Reads files under one data directory, verifying each against the manifest once.

    Files shared by all scans are parsed once per reader (`shared`), so loading many houses
    through one reader does not parse the 2.7 MB ``objpos.json`` once per house.
    """

    def __init__(self, root: Path, verify: bool) -> None:
        self.root = root
        self.verify = verify
        self._shared: dict[str, Any] = {}

    def path(self, relative: str) -> Path:
        if self.verify:
            verify_file(self.root, relative)
        return self.root / relative

    def json(self, relative: str) -> Any:
        """Parse first, then verify: a malformed file is reported as malformed JSON."""
        path = self.root / relative
        raw = read_bytes(path)
        data = parse_json(path, raw)
        if self.verify:
            verify_file(self.root, relative, raw)
        return data

    def shared(self, key: str, build: Callable[[], Any]) -> Any:
        """``build()`` once per reader: the parsed form of a file that all scans share."""
        if key not in self._shared:
            self._shared[key] = build()
        return self._shared[key]

    def regions_cvdn(self, scan: str, known: set[str]) -> dict[str, int]:
        """Parse (malformed JSON is reported as such), verify, then check the viewpoints."""
        path = self.root / CVDN_REGIONS
        data = self.shared(CVDN_REGIONS, lambda: self.json(CVDN_REGIONS))
        regions = cvdn_regions(data, path, scan)
        _check_known(path, regions, known)
        return regions

    def labels(self, scan: str) -> tuple[dict[str, str], str | None]:
        """Viewpoint labels: the train classification lists, then mele, then the test lists.

        The sources cover disjoint scans (59 train, 10 val, 16 test), so the order only
        decides which files a scan needs: each one is part of the layout once it is reached,
        and a missing one is an error, not "no labels" (which would silently drop every room
        label of the house). House-I (mele) and house-II (train lists) never need the test
        lists, so ``shared/data/houses/raw`` (which lacks them) still loads both.
        """
        found = self._classification(CLASS_IMAGES, CLASS_LABELS).get(scan)
        if found:
            return found, "matterport_region_classification"
        mele = self.shared(MELE, lambda: safe_unpickle(self.path(MELE)))
        found = mele_labels(mele, self.root / MELE, scan)
        if found:
            return found, "mele"
        found = self._classification(TEST_CLASS_IMAGES, TEST_CLASS_LABELS).get(scan)
        if found:
            return found, "matterport_region_classification"
        return {}, None

    def _classification(self, images: str, labels: str) -> dict[str, dict[str, str]]:
        return self.shared(
            images, lambda: read_classification_index(self.path(images), self.path(labels))
        )

    def sstk(self) -> dict[str, dict[str, str]]:
        """sstk-metadata rows by scan id. The file itself is required: without it rooms
        without viewpoints would vanish."""

        def build() -> dict[str, dict[str, str]]:
            rows = csv.DictReader(read_text(self.path(SSTK)).splitlines())
            return {row["id"]: row for row in rows if row.get("id")}

        return self.shared(SSTK, build)


def _check_known(path: Path, mapping: dict[str, Any], known: set[str]) -> None:
    """A viewpoint referenced by a room file must exist in the connectivity file."""
    for vp in mapping:
        if vp not in known:
            raise DataError(f"{path}: viewpoint {vp} is referenced but absent from the house")


def _position(record: dict[str, Any]) -> tuple[float, float, float]:
    pose = record["pose"]
    return (float(pose[3]), float(pose[7]), float(pose[11]))


def _fetch_hint(scan: str) -> str:
    """The command that fetches a missing scan: the whole download when the scan belongs to a
    named set, since a set's scans are missing together (11 of them for r2r-val-unseen)."""
    sets = ", ".join(s.name for s in house_sets().values() if scan in s.scans)
    every = f"`gvdn data download --all` fetches all 90 scans, those of {sets} included"
    if scan in HOUSE_SCANS.values():
        return "`gvdn data download` fetches it with the other paper house" + (f"; {every}" if sets else "")
    if sets:
        return f"a scan of {sets}: {every}; `--house {scan}` fetches this one"
    return f"`gvdn data download --house {scan}` fetches it"


def _read_connectivity(reader: _Reader, scan: str) -> dict[str, Any]:
    """Included viewpoint records, their unobstructed neighbours and the included viewpoints
    in their line of sight (``visible``; not symmetric in MatterSim's files), validated."""
    relative = CONNECTIVITY.format(scan=scan)
    path = reader.root / relative
    if not path.exists():
        raise DataError(f"{path}: file not found ({_fetch_hint(scan)})")
    data = reader.json(relative)
    if not isinstance(data, list) or not data:
        raise DataError(f"{path}: expected a non-empty list of viewpoint records")
    n = len(data)
    for i, rec in enumerate(data):
        _check_record(path, i, rec, n)
    included = [i for i, rec in enumerate(data) if rec["included"]]
    neighbors: dict[str, tuple[str, ...]] = {}
    for i in included:
        rec = data[i]
        for j, linked in enumerate(rec["unobstructed"]):
            if linked and not data[j]["unobstructed"][i]:
                raise DataError(
                    f"{path}: asymmetric edge {rec['image_id']} -> {data[j]['image_id']}"
                )
        neighbors[rec["image_id"]] = tuple(
            sorted(
                data[j]["image_id"]
                for j, linked in enumerate(rec["unobstructed"])
                if linked and j != i and data[j]["included"]
            )
        )
    line_of_sight = {
        data[i]["image_id"]: tuple(
            sorted(
                data[j]["image_id"]
                for j, seen in enumerate(data[i]["visible"])
                if seen and j != i and data[j]["included"]
            )
        )
        for i in included
    }
    return {
        "records": [data[i] for i in included],
        "neighbors": neighbors,
        "line_of_sight": line_of_sight,
        "all_ids": {rec["image_id"] for rec in data},
    }


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_record(path: Path, i: int, rec: Any, n: int) -> None:
    """One connectivity record must have the fields and types MatterSim writes."""
    keys = ("image_id", "pose", "included", "unobstructed", "visible", "height")
    if not isinstance(rec, dict) or any(k not in rec for k in keys):
        raise DataError(f"{path}: record {i} lacks one of {', '.join(keys)}")
    if not isinstance(rec["image_id"], str):
        raise DataError(f"{path}: record {i} has a non-string image_id")
    pose = rec["pose"]
    if not isinstance(pose, list) or len(pose) != 16 or not all(map(_is_number, pose)):
        raise DataError(f"{path}: record {i} ({rec['image_id']}) has no 4x4 numeric pose")
    if not _is_number(rec["height"]):
        raise DataError(f"{path}: record {i} ({rec['image_id']}) has a non-numeric height")
    for field, values in (("pose", pose), ("height", [rec["height"]])):
        if not all(map(math.isfinite, values)):  # JSON's NaN and Infinity parse as floats
            raise DataError(f"{path}: record {i} ({rec['image_id']}) {field} holds NaN or "
                            "infinite values")  # fmt: skip
    for key in ("unobstructed", "visible"):
        if not isinstance(rec[key], list):
            raise DataError(f"{path}: record {i} ({rec['image_id']}) {key} is not a list")
        if len(rec[key]) != n:
            raise DataError(
                f"{path}: record {i} ({rec['image_id']}) {key} references {len(rec[key])}"
                f" viewpoints but the file has {n}"
            )


def _scan_metadata(reader: _Reader, scan: str) -> tuple[int | None, int, str | None]:
    """(number of levels, number of regions, split) from sstk-metadata; (None, 0, None) if the
    scan is not listed.

    sstk gives half levels for three split-level scans (``2.5``, ``4.5``, ``1.5``): a half
    level is a level one stands on, so it counts as one (k = ceil(nlevels) floors).
    """
    row = reader.sstk().get(scan)
    if row is None:
        return None, 0, None
    try:
        n_levels = math.ceil(float(row["nlevels"]))
        n_regions = int(row["nregions"])
    except (KeyError, TypeError, ValueError):
        raise DataError(f"{reader.root / SSTK}: bad nlevels/nregions for {scan}") from None
    if n_levels < 1 or n_regions < 0:
        raise DataError(f"{reader.root / SSTK}: bad nlevels/nregions for {scan}")
    return n_levels, n_regions, row.get("split") or None


def _rooms(
    viewpoints: tuple[Viewpoint, ...],
    n_regions: int,
    labels: dict[str, str],
    label_source: str | None,
    official: dict[str, int],
) -> tuple[Room, ...]:
    out = []
    for region in range(n_regions):
        members = [vp for vp in viewpoints if vp.region == region]
        own = tuple(vp.id for vp in members if vp.id in official)
        derived = tuple(vp.id for vp in members if vp.id not in official)
        found = [labels[v] for v in own if labels.get(v, NO_LABEL) != NO_LABEL]
        label = Counter(found).most_common(1)[0][0] if found else None
        floors = Counter(vp.floor for vp in members).most_common()
        out.append(
            Room(
                id=region,
                label=label,
                label_code=LABEL_TO_CODE.get(label) if label else None,
                label_source=label_source if label else None,
                floor=floors[0][0] if floors else None,
                viewpoints=own,
                derived_viewpoints=derived,
            )
        )
    return tuple(out)


def _objects(
    reader: _Reader,
    scan: str,
    viewpoints: tuple[Viewpoint, ...],
    floor_heights: tuple[float, ...],
) -> tuple[HouseObject, ...]:
    """Every Matterport object of the scan, with its REVERIE views, floor and region."""
    objpos_path = reader.root / OBJPOS
    objpos = reader.shared(OBJPOS, lambda: reader.json(OBJPOS))
    if not isinstance(objpos, dict) or scan not in objpos:
        raise DataError(f"{objpos_path}: scan {scan} is not listed")
    names: dict[int, str] = {}
    views: dict[int, dict[str, ObjectViews]] = {}
    listed: dict[int, list[str]] = {}
    for vp in viewpoints:
        _read_bbox_file(reader, scan, vp.id, names, views, listed)
    lookup = derive.ViewpointLookup(viewpoints)
    out = []
    for oid, position in _object_centres(objpos_path, objpos[scan], scan):
        floor = derive.object_floor(position[2], floor_heights)
        obj_views = views.get(oid, {})
        region, method = derive.object_region(
            position, floor, obj_views, listed.get(oid, []), lookup
        )
        raw = names.get(oid)
        out.append(
            HouseObject(
                id=oid,
                category=raw.replace("#", " ") if raw else None,
                position=position,
                floor=floor,
                region=region,
                region_method=method,
                views=obj_views,
                listed_without_views=tuple(listed.get(oid, [])),
            )
        )
    unknown = set(views) - {o.id for o in out}
    if unknown:
        raise DataError(f"{objpos_path}: objects {sorted(unknown)[:5]} have boxes but no entry")
    return tuple(out)


def _object_centres(
    path: Path, entries: Any, scan: str
) -> list[tuple[int, tuple[float, float, float]]]:
    """objpos.json's ``{object id: [x, y, z]}`` of one scan, sorted by id, validated."""
    if not isinstance(entries, dict):
        raise DataError(f"{path}: scan {scan} is not an {{object id: [x, y, z]}} map")
    out = []
    for key, centre in entries.items():
        if not (
            str(key).isdigit()
            and isinstance(centre, list)
            and len(centre) == 3
            and all(map(_is_number, centre))
        ):
            raise DataError(f"{path}: scan {scan} object {key!r} is not an id with [x, y, z]")
        if not all(map(math.isfinite, centre)):
            raise DataError(f"{path}: scan {scan} object {key!r} centre holds NaN or infinite "
                            "values")  # fmt: skip
        out.append((int(key), (float(centre[0]), float(centre[1]), float(centre[2]))))
    return sorted(out)


def _read_bbox_file(
    reader: _Reader,
    scan: str,
    viewpoint: str,
    names: dict[int, str],
    views: dict[int, dict[str, ObjectViews]],
    listed: dict[int, list[str]],
) -> None:
    relative = BBOX.format(scan=scan, viewpoint=viewpoint)
    path = reader.root / relative
    data = reader.json(relative)
    if (
        not isinstance(data, dict)
        or set(data) != {viewpoint}
        or not isinstance(data[viewpoint], dict)
    ):
        raise DataError(f"{path}: expected one key, the viewpoint {viewpoint}, holding a map")
    for key, entry in data[viewpoint].items():
        try:
            oid = int(key)
            name = str(entry["name"])
            indices = tuple(int(v) for v in entry["visible_pos"])
            boxes = tuple(tuple(int(x) for x in b) for b in entry["bbox2d"])
        except (KeyError, TypeError, ValueError):
            raise DataError(f"{path}: object {key} lacks name/visible_pos/bbox2d") from None
        if len(indices) != len(boxes) or any(len(b) != 4 for b in boxes):
            raise DataError(f"{path}: object {key} has {len(indices)} views, {len(boxes)} boxes")
        if any(not 0 <= v < N_VIEWS for v in indices):
            raise DataError(f"{path}: object {key} has a view index outside 0..35")
        names.setdefault(oid, name)
        if indices:
            four = tuple((b[0], b[1], b[2], b[3]) for b in boxes)  # each of 4, checked above
            views.setdefault(oid, {})[viewpoint] = ObjectViews(indices, four)
        else:
            listed.setdefault(oid, []).append(viewpoint)
