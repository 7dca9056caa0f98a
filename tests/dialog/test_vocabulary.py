"""The shared dialog vocabulary of several houses (docs/design.md §9): a sorted union, same for any order."""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.dialog.acts import SLOTLESS_ROBOT_ACTS, action_names
from gvdn.dialog.vocabulary import positions_in, union_vocabulary
from gvdn.errors import ConfigError
from gvdn.world import House, generate_house


def test_union_of_the_paper_houses_is_their_68_categories(house_i: House, house_ii: House) -> None:
    """Data README §6: 37 + 38 categories, 68 distinct over both houses."""
    union = union_vocabulary([house_i, house_ii])
    assert len(house_i.vocabulary) == 37 and len(house_ii.vocabulary) == 38
    assert len(union) == 68
    assert list(union) == sorted(set(house_i.categories) | set(house_ii.categories))
    assert union == union_vocabulary([house_ii, house_i, house_i])


def test_one_house_gives_its_own_vocabulary(real_house: House) -> None:
    assert union_vocabulary([real_house]) == real_house.vocabulary


def test_each_house_sits_at_its_positions(house_i: House, house_ii: House) -> None:
    union = union_vocabulary([house_i, house_ii])
    for house in (house_i, house_ii):
        where = positions_in(house.vocabulary, union)
        assert [union[i] for i in where] == list(house.vocabulary)
        assert (np.diff(where) > 0).all()  # both sorted: the order is kept


def test_dialog_actions_from_the_union(house_i: House, house_ii: House) -> None:
    """One action list for both houses: every inform of either house, each once."""
    names = action_names(union_vocabulary([house_i, house_ii]))
    assert len(names) == len(SLOTLESS_ROBOT_ACTS) + 68
    assert len(set(names)) == len(names)
    for house in (house_i, house_ii):
        assert {f"inform({c})" for c in house.vocabulary} <= set(names)


def test_category_lists_and_generated_houses() -> None:
    a, b = generate_house(0), generate_house(1)
    union = union_vocabulary([a, list(b.vocabulary), ["zebra", "apple"]])
    assert union == tuple(sorted(set(a.vocabulary) | set(b.vocabulary) | {"zebra", "apple"}))
    assert union_vocabulary([]) == ()


def test_bad_input_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="'kitchen'"):
        union_vocabulary(["kitchen"])  # a bare string is not a list of categories
    with pytest.raises(ConfigError, match="'unicorn'"):
        positions_in(["sink", "unicorn"], ("sink", "table"))
