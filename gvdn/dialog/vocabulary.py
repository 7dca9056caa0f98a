"""The dialog vocabulary of an experiment over several houses (docs/design.md §9).

One house's dialog actions and state are built from its own categories (`House.vocabulary`).
A run that trains or evaluates on several houses needs one action set and one state layout
for all of them, so its vocabulary is the sorted union of its houses' categories: the same
category has the same action index and state slot in every house, and a house's own
categories sit at known positions inside it (`positions_in`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError
from gvdn.world.house import House


def union_vocabulary(sources: Iterable[House | Sequence[str]]) -> tuple[str, ...]:
    """The sorted union of the categories of several houses (or of category lists).

    Sorted by name, so it depends only on the set of houses, not on their order; for one
    house it equals ``house.vocabulary``.
    """
    out: set[str] = set()
    for source in sources:
        categories = source.vocabulary if isinstance(source, House) else source
        if isinstance(categories, str):
            raise ConfigError(f"expected a house or a list of categories, got {categories!r}")
        out.update(categories)
    return tuple(sorted(out))


def positions_in(categories: Sequence[str], vocabulary: Sequence[str]) -> NDArray[np.int64]:
    """Index of each of ``categories`` in ``vocabulary`` (a house's slots in a shared vector).

    Raises:
        ConfigError: a category is not in the vocabulary (naming it).
    """
    index = {c: i for i, c in enumerate(vocabulary)}
    missing = [c for c in categories if c not in index]
    if missing:
        raise ConfigError(
            f"{len(missing)} categories are not in the vocabulary, e.g. {missing[0]!r}"
        )
    return np.array([index[c] for c in categories], dtype=np.int64)
