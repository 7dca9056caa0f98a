"""Dialog memory in the central agent's state: the ``+memory`` extension (ours, not the paper's).

The paper's state (Eq. 2: the view's features ⊕ the target word) holds nothing of the dialogs:
after a failed dialog the state is what it was, so a greedy policy that prefers ``dialog``
there asks until the episode is truncated (docs/agents.md, "Dialog memory"). `DialogMemory`
adds five numbers per robot, kept by the hierarchy (`gvdn.agents.hierarchy.Coordinator`) and
appended to the observation the central agent sees:

==============  ==========================================================================
asked_here      1 if the robot held a dialog at its viewpoint earlier in the episode
failed_here     1 if a dialog at its viewpoint did not help, as the robot can tell
                (`gvdn.dialog.visible`: no commands, or a command it could not execute)
been_here       1 if it left this viewpoint before (it came back)
since_dialog    central steps since its last dialog / the step limit (1: none yet)
dialogs         dialogs held in the episode / 10, at most 1
==============  ==========================================================================
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

MEMORY_FEATURES = ("asked_here", "failed_here", "been_here", "since_dialog", "dialogs")
MEMORY_DIM = len(MEMORY_FEATURES)
DIALOG_SCALE = 10
"""dialogs counted up to this many (the feature is dialogs / 10, at most 1)"""


class DialogMemory:
    """The memory of every robot of a batch (rows: robots; viewpoints: global indices)."""

    _state_fields = ("asked", "failed", "left", "since", "count")

    def __init__(self, n_envs: int, n_viewpoints: int, max_steps: int) -> None:
        self.max_steps = max_steps
        self.asked = np.zeros((n_envs, n_viewpoints), dtype=bool)
        self.failed = np.zeros((n_envs, n_viewpoints), dtype=bool)
        self.left = np.zeros((n_envs, n_viewpoints), dtype=bool)
        self.since = np.full(n_envs, max_steps, dtype=np.int64)
        self.count = np.zeros(n_envs, dtype=np.int64)

    def features(self, viewpoints: NDArray[np.int64]) -> NDArray[np.float32]:
        """The five features of every robot at its ``viewpoints``."""
        rows = np.arange(len(viewpoints))
        return np.stack([
            self.asked[rows, viewpoints], self.failed[rows, viewpoints], self.left[rows, viewpoints],
            np.minimum(self.since, self.max_steps) / self.max_steps,
            np.minimum(self.count, DIALOG_SCALE) / DIALOG_SCALE,
        ], axis=1).astype(np.float32)  # fmt: skip

    def augment(self, obs: NDArray[np.float32], viewpoints: NDArray[np.int64]) -> NDArray[np.float32]:
        """``obs`` with the memory features appended."""
        return np.concatenate([obs, self.features(viewpoints)], axis=1)

    def record(self, before: NDArray[np.int64], after: NDArray[np.int64], asked: NDArray[np.bool_],
               helped: NDArray[np.bool_]) -> None:  # fmt: skip
        """One central step: who asked at ``before`` (and whether the dialog helped, as the robot
        can tell: `gvdn.dialog.visible.DialogHelp`, never the true success), who moved."""
        rows = np.flatnonzero(asked)
        self.asked[rows, before[rows]] = True
        failed = rows[~helped[rows]]
        self.failed[failed, before[failed]] = True
        self.count[rows] += 1
        self.since += 1
        self.since[rows] = 0
        moved = np.flatnonzero(after != before)
        self.left[moved, before[moved]] = True

    def mark_failed(self, rows: NDArray[np.int64], viewpoints: NDArray[np.int64]) -> None:
        """An earlier dialog of ``rows`` at ``viewpoints`` is judged a failure after all."""
        self.failed[rows, viewpoints] = True

    def reset(self, mask: NDArray[np.bool_]) -> None:
        """New episodes where ``mask`` is set."""
        for name in ("asked", "failed", "left"):
            getattr(self, name)[mask] = False
        self.since[mask] = self.max_steps
        self.count[mask] = 0

    def state_dict(self, rows: NDArray[np.bool_]) -> dict[str, Any]:
        """Copies of ``rows``' memory."""
        return {name: getattr(self, name)[rows].copy() for name in self._state_fields}

    def load_state_dict(self, rows: NDArray[np.bool_], state: dict[str, Any]) -> None:
        """Restore ``rows``' memory."""
        for name in self._state_fields:
            getattr(self, name)[rows] = np.asarray(state[name])
