"""The replay buffer: ring semantics, uniform sampling, exact state round trip."""

from __future__ import annotations

import numpy as np

from gvdn.agents.replay import ReplayBuffer


def _fill(buffer: ReplayBuffer, start: int, n: int) -> None:
    ids = np.arange(start, start + n)
    obs = np.repeat(ids[:, None], 3, axis=1).astype(np.float32)
    buffer.add(obs, ids % 5, ids.astype(float), obs + 0.5, ids % 2 == 0)


def test_buffer_overwrites_oldest_when_full() -> None:
    buffer = ReplayBuffer(10, 3)
    _fill(buffer, 0, 7)
    _fill(buffer, 7, 7)
    assert len(buffer) == 10
    assert sorted(buffer.reward.int().tolist()) == list(range(4, 14))


def test_batch_larger_than_capacity_keeps_newest() -> None:
    buffer = ReplayBuffer(4, 3)
    _fill(buffer, 0, 9)
    assert sorted(buffer.reward.int().tolist()) == [5, 6, 7, 8]


def test_sample_returns_consistent_rows() -> None:
    buffer = ReplayBuffer(100, 3)
    _fill(buffer, 0, 50)
    batch = buffer.sample(32, np.random.default_rng(0))
    ids = batch.obs[:, 0].numpy().astype(int)
    assert np.all(ids < 50)
    assert np.allclose(batch.next_obs[:, 0].numpy(), ids + 0.5)
    assert np.array_equal(batch.action.numpy(), ids % 5)
    assert np.array_equal(batch.terminated.numpy(), (ids % 2 == 0).astype(np.float32))


def test_state_dict_round_trip_is_exact() -> None:
    buffer = ReplayBuffer(16, 3)
    _fill(buffer, 0, 21)
    copy = ReplayBuffer(16, 3)
    copy.load_state_dict(buffer.state_dict())
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    a, b = buffer.sample(8, rng_a), copy.sample(8, rng_b)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.numpy(), y.numpy())
    assert (copy.position, copy.size) == (buffer.position, buffer.size)
