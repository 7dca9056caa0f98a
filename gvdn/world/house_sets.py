"""Named sets of houses: R2R's scan split (docs/data.md, "House sets").

R2R trains on 61 scans, validates on 11 it never saw (``val unseen``) and tests on 18 more;
the split is the ``split`` column of the sstk metadata (`gvdn.world.loaders.scan_splits`).
The sets are committed in ``house_sets.json`` beside this module (a test checks them against
the metadata), so a set name resolves without reading the data. Each set lists its scans and a
note for every scan that needs one (no room labels; one without any target would be left out,
and said so): nothing is dropped silently.

A set name stands wherever a list of houses can: ``--house r2r-train``, ``house = "r2r-train"``
in a TOML config, ``train_houses = "r2r-train"`` in a cross-house spec, and it names run
directories (``gvdn-a__r2r-train__0``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import cache
from importlib import resources

from gvdn.errors import ConfigError


@dataclass(frozen=True)
class HouseSet:
    """A named set of scans."""

    name: str
    split: str
    """the sstk metadata's split the set is taken from"""
    scans: tuple[str, ...]
    notes: dict[str, str]
    """scan → why it needs a word (kept without room labels, or left out and why)"""

    @property
    def left_out(self) -> dict[str, str]:
        """Scans of the split that are not in the set, with the reason."""
        return {s: n for s, n in self.notes.items() if n.startswith("left out")}


@cache
def house_sets() -> dict[str, HouseSet]:
    """Every named set, by name."""
    data = json.loads((resources.files("gvdn.world") / "house_sets.json").read_text(encoding="utf-8"))
    return {
        name: HouseSet(name, s["split"], tuple(c for c in s["scans"] if not s["notes"].get(c, "").startswith("left out")),
                       dict(s["notes"]))
        for name, s in data["sets"].items()
    }  # fmt: skip


def house_set(name: str) -> HouseSet:
    """One set by name; an unknown name is an error that lists the sets."""
    sets = house_sets()
    if name not in sets:
        raise ConfigError(f"unknown house set {name!r}: the sets are {', '.join(sets)}")
    return sets[name]


def is_house_set(name: str) -> bool:
    """Whether ``name`` names a set (``r2r-*``)."""
    return name in house_sets()


def expand_houses(houses: str) -> list[str]:
    """The houses of a ``house`` field: names joined by commas, each a house or a set name
    (expanded to its scans). Names are distinct after expansion."""
    names = [h.strip() for h in houses.split(",")]
    if not all(names):
        raise ConfigError(f"house must be a name or distinct names joined by commas, got {houses!r}")
    out: list[str] = []
    for name in names:
        if name.startswith("r2r-") and not is_house_set(name):
            house_set(name)  # the error listing the sets
        out += list(house_set(name).scans) if is_house_set(name) else [name]
    if len(set(out)) != len(out):
        twice = next(h for h in out if out.count(h) > 1)
        raise ConfigError(f"house {twice!r} is named twice in {houses!r}")
    return out


MAX_LABEL = 120
"""the longest ``house`` field a run directory's name holds as it is (the published
cross-house runs' 8 joined scan ids, 95 characters, keep their names)"""


def houses_label(houses: str) -> str:
    """A ``house`` field as a file-name part: itself when short (a set name, a few scans),
    else its first name, the count of the others and a hash of the whole
    (``HxpKQynjfin+11-3f2a9c1e``): 61 scan ids do not fit a file name."""
    if len(houses) <= MAX_LABEL:
        return houses
    names = [h.strip() for h in houses.split(",")]
    digest = hashlib.sha1(houses.encode()).hexdigest()[:8]
    return f"{names[0]}+{len(names) - 1}-{digest}"
