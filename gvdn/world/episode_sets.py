"""The committed episode files, read: what an episode file holds and where the package keeps them.

An *episode file* lists, per house and split, episodes as ``(target, start pose, noise seed)``;
the committed ones sit in ``gvdn/benchmark/episodes/`` (house-I and house-II, ``val`` and
``test``, 500 episodes each; 100 per scan of ``r2r-val-unseen`` and ``r2r-test``). This module
only reads them, so that the training side (the cross-house experiment's unseen evaluation,
`gvdn.experiments.cross_house`) can play them without importing the benchmark above it.
Drawing and writing them, and evaluating a policy on them, is `gvdn.benchmark`, which
re-exports every name here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from gvdn.errors import ConfigError
from gvdn.world.files import EPISODES_LIMIT, check_structure, read_text
from gvdn.world.house import N_ELEVATIONS, N_HEADINGS
from gvdn.world.house_sets import house_set

EPISODES_FORMAT = "gvdn-episodes"


@dataclass(frozen=True)
class Episode:
    """One benchmark episode."""

    target: str
    """the target category"""
    start_pose: tuple[str, int, int]
    """(viewpoint id, heading index, elevation index)"""
    noise_seed: int
    """seeds the episode's action noise (`reset(seed=...)` of the environment)"""


@dataclass(frozen=True)
class EpisodeSet:
    """An episode file's contents."""

    house: str
    scan: str
    split: str
    seed: int
    episodes: tuple[Episode, ...]


MAX_NOISE_SEED = 2**63 - 1
"""noise seeds are JSON integers 0 … 2**63 − 1 (numpy refuses a negative one)"""


def read_episodes(path: str | Path) -> EpisodeSet:
    """An episode file; a missing or malformed one is a one-line error naming it. Seeds and
    indices must be JSON integers in range (``1.9`` is not silently 1, ``true`` not 1), and
    the file must hold at least one episode (none would score "success nan")."""
    path = Path(path)
    try:
        text = read_text(path, EPISODES_LIMIT, "episode file")
        check_structure(path, text, "episode file")  # no RecursionError from json.loads
        data = json.loads(text)
        if not isinstance(data, dict) or data.get("format") != EPISODES_FORMAT:
            raise ValueError(f"not a {EPISODES_FORMAT} file")
        if not isinstance(data["episodes"], list) or not data["episodes"]:
            raise ValueError("it lists no episodes")
        episodes = tuple(_episode(i, e) for i, e in enumerate(data["episodes"]))
        return EpisodeSet(str(data["house"]), str(data["scan"]), str(data["split"]),
                          _integer(data["seed"], "seed", MAX_NOISE_SEED), episodes)  # fmt: skip
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except (ValueError, KeyError, TypeError, IndexError, AttributeError) as exc:
        raise ConfigError(f"{path}: not an episode file ({exc})") from None


def _episode(i: int, e: dict) -> Episode:
    """Episode ``i`` of a file, its fields type-checked."""
    viewpoint, heading, elevation = e["start_pose"]
    where = f"episode {i}"
    return Episode(str(e["target"]), (str(viewpoint), _integer(heading, f"{where}: heading", N_HEADINGS - 1),
                                      _integer(elevation, f"{where}: elevation", N_ELEVATIONS - 1)),
                   _integer(e["noise_seed"], f"{where}: noise_seed", MAX_NOISE_SEED))  # fmt: skip


def _integer(value: object, name: str, high: int) -> int:
    """A JSON integer 0 … ``high`` (a bool, a float or a string is refused, not converted)."""
    if not (isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= high):
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:39] + "…"
        raise ValueError(f"{name} must be an integer 0 … {high}, got {shown}")
    return value


def committed_episodes(house: str, split: str = "val") -> EpisodeSet:
    """One of the committed episode files: house-I or house-II, ``val`` or ``test`` (500
    episodes), or a scan of ``r2r-val-unseen`` (``val``) or ``r2r-test`` (``test``; 100
    episodes, the file named by the scan id)."""
    name = f"{house}_{split}.json"
    # the folder through `gvdn`: resources.files("gvdn.benchmark") would import the benchmark
    source = resources.files("gvdn") / "benchmark" / "episodes" / name
    if not source.is_file():
        raise ConfigError(f"no committed episode file {name}: houses house-I, house-II, the scans of "
                          f"{', '.join(SET_SPLITS)}; splits val, test")  # fmt: skip
    with resources.as_file(source) as path:
        return read_episodes(path)


SET_SPLITS = {"r2r-val-unseen": "val", "r2r-test": "test"}
"""the named house sets with committed episode files, and the split of their files"""
SET_EPISODES = 100
"""episodes per scan in a set's files (11 + 18 scans; the issue's script measurements used 100)"""


def set_episodes(name: str) -> list[EpisodeSet]:
    """The committed episode files of every scan of a named house set (``r2r-val-unseen``:
    split ``val``, seed 20240; ``r2r-test``: split ``test``, seed 20241), in the set's order."""
    scans = house_set(name).scans
    if name not in SET_SPLITS:
        raise ConfigError(f"house set {name!r} has no committed episodes: {', '.join(SET_SPLITS)} have")
    return [committed_episodes(scan, SET_SPLITS[name]) for scan in scans]
