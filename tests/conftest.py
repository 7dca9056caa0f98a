"""Shared fixtures: the real houses (from $GVDN_DATA_DIR or ../shared) and procedural ones.

Tests that need the real data skip cleanly when it is absent; CI always has it
(`.ci/run` and the Makefile point GVDN_DATA_DIR at ../shared/data/matterport/raw, all 90
scans, or at ../shared/data/houses/raw, the two paper houses, where the former is absent).
Tests of all 90 scans (`requires_all_scans`) run only on the first.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

import gvdn  # noqa: F401  (registers the environments)
from gvdn.world import HOUSE_SCANS, generate_house, load_house
from gvdn.world.data import files_for, manifest_scans
from gvdn.world.house import House
from gvdn.world.procedural import PlacedObject, build_house

REPO = Path(__file__).resolve().parents[1]
DATA_DIR = Path(
    os.environ.get("GVDN_DATA_DIR") or REPO.parent / "shared" / "data" / "matterport" / "raw"
)
if not os.environ.get("GVDN_DATA_DIR") and not DATA_DIR.is_dir():
    DATA_DIR = REPO.parent / "shared" / "data" / "houses" / "raw"
SHARED_DATA = DATA_DIR.parent.parent
"""``shared/data``: both layouts (houses/raw, matterport/raw) sit two levels below it"""
SHARED_HOUSES = SHARED_DATA / "houses"
"""holds house-I.json, house-II.json, manifest.json, derived/, README.md"""
SHARED_MATTERPORT = SHARED_DATA / "matterport"
"""holds the 90 scans' manifest.json and README.md"""
MATTERSIM_DIR = SHARED_DATA / "mattersim"
MATTERSIM_ORACLE = MATTERSIM_DIR / "8194nk5LbLH_transitions.json"
HAVE_DATA = (DATA_DIR / "connectivity").is_dir() and MATTERSIM_ORACLE.is_file()
HAVE_ALL_SCANS = HAVE_DATA and all(
    (DATA_DIR / f"connectivity/{scan}_connectivity.json").is_file() for scan in manifest_scans()
)
EXPECT_DATA = bool(os.environ.get("GVDN_DATA_DIR"))
"""the Makefile and .ci/run set GVDN_DATA_DIR: then missing data fails the run, never skips"""

requires_data = pytest.mark.skipif(not HAVE_DATA, reason=f"house data not found at {DATA_DIR}")
requires_all_scans = pytest.mark.skipif(
    not HAVE_ALL_SCANS,
    reason=f"the 90 scans' data is not at {DATA_DIR} (it holds the two paper houses only)",
)


def copy_houses_raw(data_dir: Path, destination: Path) -> Path:
    """A private, writable copy of the files house-I and house-II need (whichever layout
    ``data_dir`` has: copying all 10,667 files of the 90 scans per test would be slow)."""
    for relative in files_for(HOUSE_SCANS.values()):
        source = data_dir / relative
        if source.is_file():
            (destination / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, destination / relative)
    return destination


def pytest_sessionstart(session: pytest.Session) -> None:
    """With GVDN_DATA_DIR set, the data-dependent tests must run: stop if the data is absent."""
    if EXPECT_DATA and not HAVE_DATA:
        pytest.exit(
            f"GVDN_DATA_DIR={DATA_DIR} lacks the house data or the MatterSim oracle "
            f"({MATTERSIM_ORACLE}); the data-dependent tests would be skipped",
            returncode=1,
        )


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The raw data directory (skips the test if absent and GVDN_DATA_DIR is not set)."""
    if not HAVE_DATA:
        pytest.skip(f"house data not found at {DATA_DIR}")
    return DATA_DIR


@pytest.fixture(scope="session")
def house_i(data_dir: Path) -> House:
    """House-I (scan 8194nk5LbLH) loaded from the public files."""
    return load_house("house-I", data_dir)


@pytest.fixture(scope="session")
def house_ii(data_dir: Path) -> House:
    """House-II (scan JF19kD82Mey) loaded from the public files."""
    return load_house("house-II", data_dir)


@pytest.fixture(scope="session", params=["house-I", "house-II"])
def real_house(request: pytest.FixtureRequest, data_dir: Path) -> House:
    """Each real house in turn."""
    return load_house(request.param, data_dir)


@pytest.fixture(scope="session")
def small_house() -> House:
    """A small procedural house (2 floors, 3 rooms per floor)."""
    return generate_house(0)


Z = 1.5
"""camera height of door_house's viewpoints (metres)"""


@pytest.fixture(scope="session")
def door_house() -> House:
    """A two-room procedural house built for hand-worked dialog cases.

    A kitchen (room 0: vp0 at x=1, vp1 at x=3) and a living room (room 1: vp2 at
    x=5.5, vp3 at x=7.5, vp4 at (6.5, 1.0)), joined by a door, all at y=2.5 except vp4, in a
    chain vp0–vp1–vp2 and a triangle vp2–vp3–vp4. Objects:

    * ``sink`` in the kitchen near vp0 — only the kitchen holds one;
    * ``lamp`` in the living room just past the door (x=4.6): seen from both kitchen viewpoints
      through the door, but largest from vp2, so its room is the living room;
    * ``clock`` at the living room's far wall (x=8.5): the single-instance target, faced from vp2
      and vp3 at heading 3 (90°, +x);
    * a ``chair`` in each room: informing it narrows nothing.
    """
    positions = [(1.0, 2.5, Z), (3.0, 2.5, Z), (5.5, 2.5, Z), (7.5, 2.5, Z), (6.5, 1.0, Z)]
    objects = [
        PlacedObject("sink", 0, (0.3, 2.5, 1.0), 0.3),
        PlacedObject("lamp", 1, (4.6, 2.5, 1.5), 0.3),
        PlacedObject("clock", 1, (8.5, 2.5, 1.5), 0.3),
        PlacedObject("chair", 0, (2.0, 4.0, 0.5), 0.4),
        PlacedObject("chair", 1, (6.5, 4.0, 0.5), 0.4),
    ]
    return build_house(
        "door-test",
        positions,
        [0, 0, 1, 1, 1],
        [(0, 1), (1, 2), (2, 3), (2, 4), (3, 4)],
        ["kitchen", "living room"],
        objects,
        {(0, 1), (1, 0)},
    )
