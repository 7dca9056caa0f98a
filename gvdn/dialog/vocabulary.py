"""The dialog vocabulary: the objects a robot may name and an operator can place (docs/dialog.md §11).

**Which labels.** The houses' categories are REVERIE's box names, written by Matterport's
annotators. Some of them are not objects a person can find on a plan: ``floor / other room``
(a surface seen through a door), ``shower wall``, ``column``, ``unknown clutter``. A dialog that
informs them can succeed with the simulated operator, whose map happens to hold such a label in
one room, and fail with a person, who sees a floor in every room. So the dialog vocabulary keeps a
label only if it names an object (`placeable`): mpcat40's structural and catch-all classes
(void, wall, floor, ceiling, column, beam; objects, misc, unlabeled) are left out, and so are
the annotators' notes written with a slash (``floor / other room``, ``sink / basin``,
``shelf /w books``, ``window /reflection``). Concretely a label is left out when

1. it holds ``/`` or ``\\`` (two names, a place or a content: a note, not a name), or it says
   ``other room``;
2. one of its words is a catch-all (`CATCH_ALL`: ``object``, ``clutter``, ``unknown``, ``stuff``, ...);
3. its head word (the last, or the one before a trailing `QUALIFIERS` word such as ``behind``)
   is a structure (`STRUCTURE`: ``wall``, ``floor``, ``ceiling``, ``column``, ``pillar``, ``beam``).

So ``floor lamp``, ``ceiling fan`` and ``wall clock`` stay (objects named after where they
hang); ``shower wall``, ``closet floor`` and ``wall behind`` go. Over the 90 scans 162 of 1,325
labels go (`gvdn houses --vocabulary` lists them per house). Navigation features are not
touched: they see every label.

**Two rules.** ``objects`` (the default) is the rule above; ``reverie`` keeps every label, as
every run made before it did. A run records its rule in ``[operator] vocabulary``; a saved
config without it is read as ``reverie`` (`gvdn.experiments.config.saved_config`), so published
policies act as they were trained.

**Several houses.** A run over several houses needs one action set and one state layout, so its
vocabulary is the sorted union of its houses' (`dialog_vocabulary`): the same category has the
same action index and state slot in every house (`positions_in`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError
from gvdn.world.house import House

OBJECTS = "objects"
"""the rule that keeps only `placeable` labels (the default)"""
REVERIE = "reverie"
"""the rule that keeps every REVERIE label (runs made before the objects rule)"""
RULES = (OBJECTS, REVERIE)

STRUCTURE = frozenset(
    "wall walls floor floors ceiling ceilings column columns pillar pillars beam beams void".split()
)
"""head words of surfaces and structure (mpcat40's void, wall, floor, ceiling, column, beam)"""
CATCH_ALL = frozenset(
    "object objects clutter cluttered unknown unkown misc miscellaneous stuff thing things "
    "unlabeled unlabelled".split()
)
"""words of catch-all labels (mpcat40's objects, misc, unlabeled)"""
QUALIFIERS = frozenset("behind side top bottom corner part".split())
"""trailing words that say where on the head word, not what (``wall behind``)"""


def excluded_because(label: str) -> str | None:
    """Why a label is not in the objects vocabulary (None: it is): ``note``, ``catch-all`` or
    ``structure`` (the module docstring's rules 1-3)."""
    words = re.sub(r"[/\\]", " / ", label.lower()).split()
    if "/" in words or "otherroom" in words or ("other" in words and "room" in words):
        return "note"
    if CATCH_ALL.intersection(words):
        return "catch-all"
    head = words[-2] if len(words) > 1 and words[-1] in QUALIFIERS else words[-1] if words else ""
    return "structure" if head in STRUCTURE else None


def placeable(label: str) -> bool:
    """Whether a label names an object a person can find on a plan (the objects rule)."""
    return excluded_because(label) is None


def check_rule(rule: str) -> str:
    """The rule itself, or a ConfigError naming the rules."""
    if rule not in RULES:
        raise ConfigError(f"unknown dialog vocabulary {rule!r}: use one of {', '.join(RULES)}")
    return rule


def house_vocabulary(house: House, rule: str = OBJECTS) -> tuple[str, ...]:
    """One house's dialog vocabulary under a rule, sorted (cached on the house)."""
    key = ("dialog_vocabulary", check_rule(rule))
    if key not in house.cache:
        keep = placeable if rule == OBJECTS else (lambda _: True)
        house.cache[key] = tuple(c for c in house.vocabulary if keep(c))
    return house.cache[key]


def dialog_vocabulary(sources: House | Iterable[House | Sequence[str]], rule: str = OBJECTS) -> tuple[str, ...]:
    """The sorted union of the dialog vocabularies of several houses (or of category lists,
    filtered by the same rule); for one house its `house_vocabulary`.

    Sorted by name, so it depends only on the set of houses, not on their order.
    """
    if isinstance(sources, House):
        return house_vocabulary(sources, rule)
    check_rule(rule)
    out: set[str] = set()
    for source in sources:
        if isinstance(source, House):
            out.update(house_vocabulary(source, rule))
            continue
        if isinstance(source, str):
            raise ConfigError(f"expected a house or a list of categories, got {source!r}")
        out.update(c for c in source if rule == REVERIE or placeable(c))
    return tuple(sorted(out))


def union_vocabulary(sources: Iterable[House | Sequence[str]]) -> tuple[str, ...]:
    """The sorted union of every label of several houses (the ``reverie`` rule)."""
    return dialog_vocabulary(sources, REVERIE)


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
