"""Shared fixtures: the real houses (from $GVDN_DATA_DIR or ../shared) and procedural ones.

Tests that need the real data skip cleanly when it is absent; CI always has it
(`.ci/run` and the Makefile point GVDN_DATA_DIR at ../shared/data/houses/raw).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import gvdn  # noqa: F401  (registers the environments)
from gvdn.world import generate_house, load_house
from gvdn.world.house import House

REPO = Path(__file__).resolve().parents[1]
DATA_DIR = Path(os.environ.get("GVDN_DATA_DIR") or REPO.parent / "shared" / "data" / "houses" / "raw")
SHARED_HOUSES = DATA_DIR.parent
"""holds house-I.json, house-II.json, manifest.json, derived/"""
MATTERSIM_DIR = DATA_DIR.parent.parent / "mattersim"
HAVE_DATA = (DATA_DIR / "connectivity").is_dir()

requires_data = pytest.mark.skipif(not HAVE_DATA, reason=f"house data not found at {DATA_DIR}")


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The raw data directory (skips the test if absent)."""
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
