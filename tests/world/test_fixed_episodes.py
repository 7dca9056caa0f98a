"""The one draw of fixed episodes (docs/design.md §11): a set, and an episode as a set of one.

The committed benchmark files pin the set draw's numbers (tests/test_benchmark.py); these tests
pin that every single fixed episode (the web page, `gvdn/Dialog-v0`, ``gvdn dialog``,
``gvdn demo``) is that draw's set of one, and what the draw of several houses gives.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gvdn.experiments.demo import choose_episode
from gvdn.web.episode import draw_episode
from gvdn.world.house import House
from gvdn.world.task import choose_targets, draw_fixed_episode, draw_fixed_episodes


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_one_fixed_episode_is_the_set_draw_of_one(house_ii: House, seed: int) -> None:
    targets = choose_targets(house_ii)
    one, many = np.random.default_rng(seed), np.random.default_rng(seed)
    target, start = draw_fixed_episode(targets, house_ii.name, one)
    [(h, t, set_start)] = draw_fixed_episodes([targets], [house_ii.name], many, 1)
    assert (h, target, start) == (0, targets[t], set_start)
    assert one.random() == many.random()  # both left the generator in the same state


def test_the_surfaces_play_the_one_draw(house_ii: House) -> None:
    targets = choose_targets(house_ii)
    for seed in range(20):
        spec = draw_episode(house_ii, targets, None, seed)
        rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0])
        assert (spec.target, spec.start_pose) == draw_fixed_episode(targets, house_ii.name, rng)
        index, start = choose_episode(targets, None, seed, house_ii.name)
        drawn = draw_fixed_episode(targets, house_ii.name, np.random.default_rng(seed))
        assert (targets[index], start) == drawn


def test_a_given_target_or_start_is_kept_and_only_the_rest_drawn(house_ii: House) -> None:
    targets = choose_targets(house_ii)
    rng = np.random.default_rng(5)
    target, start = draw_fixed_episode(targets, house_ii.name, rng, targets[2])
    assert target is targets[2] and start in set(targets[2].start_poses.tolist())
    target, start = draw_fixed_episode(targets, house_ii.name, rng, None, start=7)
    assert target in targets and start == 7


def test_a_set_over_two_houses_draws_a_house_then_one_of_its_targets(
    house_i: House, house_ii: House
) -> None:
    houses = [house_i, house_ii]
    targets = [choose_targets(h) for h in houses]
    drawn = draw_fixed_episodes(targets, [h.name for h in houses], np.random.default_rng(0), 2000)
    by_house = Counter(h for h, _, _ in drawn)
    assert 900 < by_house[0] < 1100  # uniform houses: 1000 ± 4.5 sd
    for h, t, start in drawn:
        assert start in set(targets[h][t].start_poses.tolist())
    assert {(h, t) for h, t, _ in drawn} == {(h, t) for h in (0, 1) for t in range(len(targets[h]))}
    again = draw_fixed_episodes(targets, [h.name for h in houses], np.random.default_rng(0), 2000)
    assert again == drawn
