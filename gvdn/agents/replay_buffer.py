"""Uniform experience replay for a group of seeds (paper: buffer 8000, uniform sampling).

Each seed has its own ring buffer; they are stored as preallocated ``(S, capacity, ...)``
torch tensors so that a minibatch for several seeds is one gather. Appends go through numpy
views of the same memory (torch's per-call cost is the larger part of a small append).
Sampling draws each seed's indices from that seed's own numpy Generator, so a seed's stream
does not depend on the group it trains in.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch
from numpy.typing import NDArray


class Batch(NamedTuple):
    """Minibatches of transitions, ``(S', B, ...)`` torch tensors."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor


_FIELDS = ("obs", "action", "reward", "next_obs", "terminated")


class GroupReplay:
    """One ring buffer of (s, a, r, s', terminated) per seed."""

    def __init__(self, n_seeds: int, capacity: int, obs_dim: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.obs = torch.zeros((n_seeds, capacity, obs_dim), dtype=torch.float32)
        self.next_obs = torch.zeros((n_seeds, capacity, obs_dim), dtype=torch.float32)
        self.action = torch.zeros((n_seeds, capacity), dtype=torch.int64)
        self.reward = torch.zeros((n_seeds, capacity), dtype=torch.float32)
        self.terminated = torch.zeros((n_seeds, capacity), dtype=torch.float32)
        self._views = {name: getattr(self, name).numpy() for name in _FIELDS}
        self._flat = {name: v.reshape(n_seeds * capacity, *v.shape[2:]) for name, v in self._views.items()}
        self.position = np.zeros(n_seeds, dtype=np.int64)
        self.size = np.zeros(n_seeds, dtype=np.int64)

    def add(
        self,
        seed: int,
        obs: NDArray[np.float32],
        action: NDArray[np.integer],
        reward: NDArray[np.floating],
        next_obs: NDArray[np.float32],
        terminated: NDArray[np.bool_],
    ) -> None:
        """Append transitions to one seed's buffer (its oldest are overwritten when full)."""
        n = len(action)
        if n == 0:
            return
        columns = [obs, action, reward, next_obs, terminated]
        if n > self.capacity:  # keep the newest
            columns = [x[-self.capacity :] for x in columns]
            n = self.capacity
        start = int(self.position[seed])
        rows: slice | np.ndarray = (
            slice(start, start + n)
            if start + n <= self.capacity
            else (start + np.arange(n)) % self.capacity
        )
        for name, values in zip(_FIELDS, columns, strict=True):
            self._views[name][seed, rows] = values
        self.position[seed] = (start + n) % self.capacity
        self.size[seed] = min(int(self.size[seed]) + n, self.capacity)

    def clear(self, seed: int) -> None:
        """Empty one seed's buffer (its memory is overwritten by later appends)."""
        self.position[seed] = 0
        self.size[seed] = 0

    def sample(
        self, seeds: NDArray[np.int64], batch_size: int, rngs: list[np.random.Generator]
    ) -> Batch:
        """A uniform minibatch (with replacement) from each of ``seeds``' buffers."""
        idx = np.stack([rngs[s].integers(self.size[s], size=batch_size) for s in seeds])
        rows = torch.from_numpy(np.asarray(seeds)[:, None] * self.capacity + idx).reshape(-1)
        out = []
        for name in _FIELDS:
            flat = getattr(self, name).flatten(0, 1)
            picked = flat.index_select(0, rows)
            out.append(picked.view(len(seeds), batch_size, *flat.shape[1:]))
        return Batch(*out)

    def gather_into(
        self,
        seeds: NDArray[np.int64],
        index: NDArray[np.int64],
        obs: NDArray[np.float32],
        action: NDArray[np.int64],
        reward: NDArray[np.float32],
        terminated: NDArray[np.float32],
        next_obs: NDArray[np.float32],
    ) -> None:
        """Rows ``index[j]`` of seed ``seeds[j]``'s buffer (``index``: ``(len(seeds), n)``, each
        below that seed's size) written into preallocated ``(len(seeds), n, ...)`` arrays."""
        rows = index + (seeds * self.capacity)[:, None]
        for name, out in (("obs", obs), ("action", action), ("reward", reward),
                          ("terminated", terminated), ("next_obs", next_obs)):  # fmt: skip
            np.take(self._flat[name], rows, axis=0, out=out, mode="clip")

    def seed_state(self, seed: int) -> dict[str, Any]:
        """Everything needed to restore one seed's buffer exactly."""
        n = int(self.size[seed])
        state: dict[str, Any] = {name: getattr(self, name)[seed, :n].clone() for name in _FIELDS}
        state.update(position=int(self.position[seed]), size=n)
        return state

    def load_seed_state(self, seed: int, state: dict[str, Any]) -> None:
        """Restore one seed's buffer."""
        n = int(state["size"])
        for name in _FIELDS:
            getattr(self, name)[seed, :n] = state[name]
        self.position[seed], self.size[seed] = int(state["position"]), n
