"""The group replay buffer: ring semantics per seed, uniform sampling, exact state round trip."""

from __future__ import annotations

import numpy as np

from gvdn.agents.replay_buffer import GroupReplay


def _fill(buffer: GroupReplay, seed: int, start: int, n: int) -> None:
    ids = np.arange(start, start + n)
    obs = np.repeat(ids[:, None], 3, axis=1).astype(np.float32)
    buffer.add(seed, obs, ids % 5, ids.astype(float), obs + 0.5, ids % 2 == 0)


def test_buffer_overwrites_oldest_when_full_per_seed() -> None:
    buffer = GroupReplay(2, 10, 3)
    _fill(buffer, 0, 0, 7)
    _fill(buffer, 0, 7, 7)
    _fill(buffer, 1, 100, 3)
    assert buffer.size.tolist() == [10, 3]
    assert sorted(buffer.reward[0].int().tolist()) == list(range(4, 14))
    assert sorted(buffer.reward[1, :3].int().tolist()) == [100, 101, 102]


def test_batch_larger_than_capacity_keeps_newest() -> None:
    buffer = GroupReplay(1, 4, 3)
    _fill(buffer, 0, 0, 9)
    assert sorted(buffer.reward[0].int().tolist()) == [5, 6, 7, 8]


def test_sample_returns_consistent_rows_of_each_seed() -> None:
    buffer = GroupReplay(3, 50, 3)
    for s in range(3):
        _fill(buffer, s, 1000 * s, 20 + s)
    rngs = [np.random.default_rng(s) for s in range(3)]
    batch = buffer.sample(np.array([0, 2]), 64, rngs)
    assert batch.obs.shape == (2, 64, 3) and batch.action.shape == (2, 64)
    ids = batch.reward.long()
    assert ((ids[0] >= 0) & (ids[0] < 20)).all() and ((ids[1] >= 2000) & (ids[1] < 2022)).all()
    np.testing.assert_array_equal(batch.obs[..., 0].numpy(), ids.numpy())
    np.testing.assert_array_equal(batch.next_obs.numpy(), batch.obs.numpy() + 0.5)
    np.testing.assert_array_equal(batch.action.numpy(), ids.numpy() % 5)
    np.testing.assert_array_equal(batch.terminated.numpy(), (ids.numpy() % 2 == 0).astype(np.float32))


def test_a_seeds_samples_do_not_depend_on_the_group() -> None:
    alone, group = GroupReplay(1, 30, 3), GroupReplay(4, 30, 3)
    _fill(alone, 0, 0, 25)
    for s in range(4):
        _fill(group, s, 0 if s == 2 else 500, 25)
    a = alone.sample(np.array([0]), 16, [np.random.default_rng(9)])
    rngs = [np.random.default_rng(x) for x in (1, 2, 9, 3)]
    g = group.sample(np.array([1, 2, 3]), 16, rngs)
    np.testing.assert_array_equal(a.obs[0].numpy(), g.obs[1].numpy())


def test_seed_state_round_trip_is_exact() -> None:
    buffer = GroupReplay(2, 8, 3)
    _fill(buffer, 1, 0, 11)
    copy = GroupReplay(3, 8, 3)
    copy.load_seed_state(2, buffer.seed_state(1))
    assert copy.size[2] == 8 and copy.position[2] == buffer.position[1]
    a = buffer.sample(np.array([1]), 32, [None, np.random.default_rng(0)])  # type: ignore[list-item]
    b = copy.sample(np.array([2]), 32, [None, None, np.random.default_rng(0)])  # type: ignore[list-item]
    np.testing.assert_array_equal(a.obs.numpy(), b.obs.numpy())
