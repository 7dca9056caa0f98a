"""Room (Matterport region) membership and labels, from the public sources.

Region membership comes from CVDN's ``house_region_to_panorama.json`` (or, for users with
Matterport access, a ``house_segmentations/.../panorama_to_region.txt``). Labels come from the
Matterport region-classification task lists (``train_`` and ``test_room_pano_*``: 75 train and
test scans) or from mele's ``scan_to_node_to_room.pkl`` (10 val scans), read with an
unpickler that admits no globals. Five scans have no public labels at all.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path
from typing import Any

from gvdn.errors import DataError
from gvdn.world.files import DATA_LIMIT, read_limited, read_text

# Matterport's one-letter region codes (Matterport3D data_organization.md), labelled with the
# strings mele's file uses for them.
CODE_TO_LABEL: dict[str, str] = {
    "a": "bathroom",
    "b": "bedroom",
    "c": "closet",
    "d": "dining room",
    "e": "entryway/foyer/lobby",
    "f": "familyroom",
    "g": "garage",
    "h": "hallway",
    "i": "library",
    "j": "laundryroom",
    "k": "kitchen",
    "l": "living room",
    "m": "meetingroom/conferenceroom",
    "n": "lounge",
    "o": "office",
    "p": "porch/terrace/deck/driveway",
    "r": "rec/game",
    "s": "stairs",
    "t": "toilet",
    "u": "utilityroom",
    "v": "tv",
    "w": "workout/gym/exercise",
    "x": "outdoor",
    "y": "balcony",
    "z": "other room",
    "B": "bar",
    "C": "classroom",
    "D": "dining booth",
    "S": "spa/sauna",
    "Z": "junk",
}
LABEL_TO_CODE: dict[str, str] = {label: code for code, label in CODE_TO_LABEL.items()}
LABEL_TO_CODE.update({"porch/terrace/deck": "p", "laundryroom/mudroom": "j"})

# Matterport region-classification classes 1..12 (data README §3: found from the data).
CLASSIFICATION_LABELS: dict[int, str] = {
    1: "office",
    2: "lounge",
    3: "familyroom",
    4: "entryway/foyer/lobby",
    5: "dining room",
    6: "living room",
    7: "stairs",
    8: "kitchen",
    9: "porch/terrace/deck",
    10: "bathroom",
    11: "bedroom",
    12: "hallway",
}
NO_LABEL = "no label"


def cvdn_regions(data: Any, path: Path, scan: str) -> dict[str, int]:
    """One scan's viewpoint → region index from the parsed CVDN file (``path`` for errors)."""
    if not isinstance(data, dict) or scan not in data:
        raise DataError(f"{path}: scan {scan} is not listed")
    out: dict[str, int] = {}
    try:
        for region, viewpoints in data[scan].items():
            for vp in viewpoints:
                out[str(vp)] = int(region)
    except (AttributeError, TypeError, ValueError):
        raise DataError(f"{path}: scan {scan} is not a {{region: [viewpoints]}} map") from None
    return out


def read_panorama_to_region(path: Path) -> dict[str, tuple[int, str]]:
    """Read a Matterport ``panorama_to_region.txt``: viewpoint → (region index, region code).

    Each line is ``<index> <viewpoint> <region_index> <region_code>``; region −1 means none.
    """
    out: dict[str, tuple[int, str]] = {}
    for n, line in enumerate(read_text(path).splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 4:
            raise DataError(f"{path}:{n}: expected '<index> <viewpoint> <region> <code>'")
        try:
            out[fields[1]] = (int(fields[2]), fields[-1])
        except ValueError:
            raise DataError(f"{path}:{n}: region index {fields[2]!r} is not an integer") from None
    return out


def read_classification_index(image_list: Path, label_list: Path) -> dict[str, dict[str, str]]:
    """Every scan's viewpoint → label from one pair of region-classification lists.

    The image list names panoramas ``./data/mp_sb/<scan>/<viewpoint>.jpg``; line i of the
    label list is the class (1..12) of line i of the image list.
    """
    images = read_text(image_list).split()
    labels = read_text(label_list).split()
    if len(images) != len(labels):
        raise DataError(
            f"{label_list}: {len(labels)} labels for {len(images)} images in {image_list}"
        )
    out: dict[str, dict[str, str]] = {}
    for image, label in zip(images, labels, strict=True):
        parts = image.split("/")
        if len(parts) < 2:
            continue
        try:
            name = CLASSIFICATION_LABELS[int(label)]
        except (KeyError, ValueError):
            raise DataError(f"{label_list}: unknown region class {label!r}") from None
        out.setdefault(parts[-2], {})[parts[-1].rsplit(".", 1)[0]] = name
    return out


class RefusedGlobalError(pickle.UnpicklingError):
    """The pickle names a global (a class or function): refused before anything runs."""


class _NoGlobalsUnpickler(pickle.Unpickler):
    """An unpickler that refuses every global: the file may only hold builtin containers.

    Every opcode that could call code (GLOBAL, STACK_GLOBAL, INST, EXT*) must resolve its
    callable through `find_class`, so refusing here means no pickle can run anything.
    """

    def find_class(self, module: str, name: str) -> Any:
        raise RefusedGlobalError(f"the pickle names a global ({module}.{name})")


def safe_unpickle(path: Path) -> Any:
    """Unpickle a file that must contain only dicts, lists and strings; never run its code."""
    raw = read_limited(path, DATA_LIMIT, "house data file")
    try:
        return _NoGlobalsUnpickler(io.BytesIO(raw)).load()
    except RefusedGlobalError as exc:
        raise DataError(f"{path}: refused: {exc}") from None
    except Exception as exc:  # truncated or not a pickle at all
        reason = " ".join(str(exc).split())
        raise DataError(f"{path}: not a readable pickle ({type(exc).__name__}: {reason})") from None


def read_mele_labels(path: Path, scan: str) -> dict[str, str]:
    """Return viewpoint → label for one scan from mele's scan_to_node_to_room.pkl."""
    return mele_labels(safe_unpickle(path), path, scan)


def mele_labels(data: Any, path: Path, scan: str) -> dict[str, str]:
    """One scan's viewpoint → label from the unpickled mele file (``path`` for errors)."""
    if not isinstance(data, dict):
        raise DataError(f"{path}: expected a dict of scans")
    nodes = data.get(scan, {})
    if not isinstance(nodes, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in nodes.items()
    ):
        raise DataError(f"{path}: scan {scan} is not a {{viewpoint: label}} map of strings")
    return dict(nodes)
