"""Uniform experience replay (paper: buffer 8000, uniform sampling).

Storage is preallocated torch tensors, so that a minibatch is five ``index_select`` calls on
indices drawn by a numpy Generator (seeded, checkpointed): sampling costs a few microseconds
instead of numpy fancy indexing plus conversions.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch
from numpy.typing import NDArray


class Batch(NamedTuple):
    """A minibatch of transitions as torch tensors."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor


_FIELDS = ("obs", "action", "reward", "next_obs", "terminated")


class ReplayBuffer:
    """A ring buffer of (s, a, r, s', terminated); sampling is uniform with a numpy Generator."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.obs = torch.zeros((capacity, obs_dim), dtype=torch.float32)
        self.next_obs = torch.zeros((capacity, obs_dim), dtype=torch.float32)
        self.action = torch.zeros(capacity, dtype=torch.int64)
        self.reward = torch.zeros(capacity, dtype=torch.float32)
        self.terminated = torch.zeros(capacity, dtype=torch.float32)
        # numpy views of the same memory: appending through them skips torch's per-call cost
        self._views = {name: getattr(self, name).numpy() for name in _FIELDS}
        self.position = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: NDArray[np.float32],
        action: NDArray[np.integer],
        reward: NDArray[np.floating],
        next_obs: NDArray[np.float32],
        terminated: NDArray[np.bool_],
    ) -> None:
        """Append a batch of transitions (the oldest are overwritten when full)."""
        n = len(action)
        if n == 0:
            return
        columns = [obs, action, reward, next_obs, terminated]
        if n > self.capacity:  # keep the newest
            columns = [x[-self.capacity :] for x in columns]
            n = self.capacity
        start = self.position
        rows: slice | np.ndarray = (
            slice(start, start + n)
            if start + n <= self.capacity
            else (start + np.arange(n)) % self.capacity
        )
        for name, values in zip(_FIELDS, columns, strict=True):
            self._views[name][rows] = values
        self.position = int((self.position + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """A uniform minibatch (with replacement)."""
        idx = torch.from_numpy(rng.integers(self.size, size=batch_size))
        return Batch(*(getattr(self, name).index_select(0, idx) for name in _FIELDS))

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to restore the buffer exactly (tensors, for torch.save)."""
        n = self.size
        state: dict[str, Any] = {name: getattr(self, name)[:n].clone() for name in _FIELDS}
        state.update(position=self.position, size=self.size)
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from `state_dict`."""
        n = int(state["size"])
        for name in _FIELDS:
            getattr(self, name)[:n] = state[name]
        self.position, self.size = int(state["position"]), n
