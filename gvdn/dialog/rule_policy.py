"""The rule-based dialog (RBD) of the baselines: when to ask, and what to say.

After Nguyen et al.'s VNLA and HANNA, help is always on and follows a predefined pattern.

* **Trigger** (`RuleTrigger`, for N robots at once): start a dialog whenever no advised actions
  are pending and the robot has not yet asked at its current viewpoint (HANNA's
  ``already_asked``), the episode's first step included (VNLA's ``ask_first``).
* **Script** (`RuleDialogPolicy`): ``greeting``; then ``inform`` the objects the run's
  perception sees (``info["visible"]``) one per turn, largest on-screen box first; then, if the
  operator still has several rooms in mind, ``request_next_act``; then ``thanks``; then
  ``closing``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.acts import action_names
from gvdn.dialog.visible import DEFAULT_HELP, HELP_RULES
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.errors import FieldError, check_ranges


@dataclass(frozen=True)
class RuleDialogPolicy:
    """The RBD script as a dialog policy ``(state, info) -> action`` (stateless: reads info)."""

    greet: bool = True
    """open with greeting"""
    max_informs: int | None = None
    """inform at most this many objects (None: every visible one)"""
    request_next_act: bool = True
    """ask what to do next once the objects are exhausted"""
    thank: bool = True
    """say thanks before closing"""

    def __post_init__(self) -> None:
        check_ranges(self, max_informs="None or >= 0")

    def __call__(self, state: NDArray[np.float32], info: dict[str, Any]) -> int:
        """The next act's index among ``info["action_names"]``."""
        names: tuple[str, ...] = info["action_names"]
        history: list[str] = info["history"]
        for act in self._script(info):
            if act not in history:
                return names.index(act)
        return names.index("closing")

    def _script(self, info: dict[str, Any]) -> list[str]:
        script = ["greeting"] if self.greet else []
        objects = info["visible"][: self.max_informs]
        script += [f"inform({c})" for c in objects]
        if self.request_next_act:
            script.append("request_next_act")
        if self.thank:
            script.append("thanks")
        return [*script, "closing"]


@dataclass(frozen=True)
class TriggerConfig:
    """When the RBD baselines start a dialog (docs/design.md §5)."""

    ask_first: bool = True
    """ask on the episode's first step (VNLA's ask_first); False only skips that step, so the
    robot may still ask at its start viewpoint later"""
    once_per_viewpoint: bool = True
    """ask at most once per viewpoint and episode (HANNA's already_asked)"""
    max_dialogs: int = 0
    """cap on dialogs per episode, 0 = none"""
    again_after_help: bool = False
    """with ``once_per_viewpoint``: a viewpoint where the dialog helped, as the robot can tell
    (``help``), may be asked at again (the ``ask-new-viewpoint`` script: ask wherever no dialog
    has failed yet); off for the RBD baselines (HANNA's rule). Called ``again_after_success``
    before it stopped reading the dialog's true success (docs/design.md §17)"""
    help: str = DEFAULT_HELP
    """how the robot judges that a dialog helped (`gvdn.dialog.visible`): ``executed`` (the
    operator gave commands and each moved it as commanded) or ``commands`` (it gave commands);
    read by ``again_after_help`` and by the ``+memory`` methods' "failed here" feature"""

    def __post_init__(self) -> None:
        check_ranges(self, max_dialogs=">= 0")
        if self.help not in HELP_RULES:
            raise FieldError("help", f"must be one of {', '.join(HELP_RULES)}, got {self.help!r}")


class RuleTrigger:
    """The RBD trigger for N robots at once (one robot is N = 1: the `AskByRule` wrapper).

    Policy side: the env only offers the dialog action; the training loop and the wrapper use
    this one class, so the rule lives once.
    """

    _state_fields = ("asked", "dialogs", "first")

    def __init__(self, n_envs: int, n_viewpoints: int, config: TriggerConfig | None = None) -> None:
        self.config = config or TriggerConfig()
        self.again = self.config.again_after_help
        """ask again where a dialog helped (the ``ask-new-viewpoint-oracle`` reference sets it
        with its privileged judge, `gvdn.dialog.visible`)"""
        self.asked = np.zeros((n_envs, n_viewpoints), dtype=bool)
        self.dialogs = np.zeros(n_envs, dtype=np.int64)
        self.first = np.ones(n_envs, dtype=bool)

    def fire(self, viewpoints: NDArray[np.int64], pending: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Which robots start a dialog now (call once per central decision)."""
        rows = np.arange(len(viewpoints))
        ask = ~pending & ~(self.first & (not self.config.ask_first))
        if self.config.once_per_viewpoint:
            ask &= ~self.asked[rows, viewpoints]
        if self.config.max_dialogs > 0:
            ask &= self.dialogs < self.config.max_dialogs
        self.asked[rows[ask], viewpoints[ask]] = True
        self.dialogs += ask
        self.first[:] = False
        return ask

    def helped(self, mask: NDArray[np.bool_], viewpoints: NDArray[np.int64]) -> None:
        """The dialogs of ``mask``'s robots at ``viewpoints`` helped (`gvdn.dialog.visible`):
        with ``again_after_help`` those viewpoints may be asked at again."""
        if self.again and mask.any():
            rows = np.flatnonzero(mask)
            self.asked[rows, viewpoints[rows]] = False

    def failed(self, rows: NDArray[np.int64], viewpoints: NDArray[np.int64]) -> None:
        """A dialog that seemed to help at ``viewpoints`` is judged a failure after all (a
        command could not be executed): those robots do not ask there again."""
        if self.again and rows.size:
            self.asked[rows, viewpoints] = True

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """New episodes where ``mask`` is set (all robots when None)."""
        mask = np.ones(len(self.dialogs), dtype=bool) if mask is None else mask
        self.asked[mask] = False
        self.dialogs[mask] = 0
        self.first[mask] = True

    def state_dict(self) -> dict[str, Any]:
        """Copies of the state arrays."""
        return {name: getattr(self, name).copy() for name in self._state_fields}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the state arrays in place."""
        for name in self._state_fields:
            getattr(self, name)[:] = state[name]


def rule_scripts(
    houses: Any, policy: RuleDialogPolicy, visible: Any, vocabulary: Any = None
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The script of every viewpoint as action indices ``(viewpoints, longest)`` and lengths.

    The RBD robot only says its own script, so its history is always a prefix of it and the
    act of turn ``t`` is the script's ``t``-th (then ``closing``): the same acts `__call__`
    chooses, without a Python call per turn. ``houses`` is a house or a list of them (their
    viewpoints numbered one after the other); ``visible(house, v)`` gives a viewpoint's Objs;
    the indices are into the actions of ``vocabulary`` (default: the one house's own).
    """
    houses = list(houses) if isinstance(houses, list | tuple) else [houses]
    vocab = dialog_vocabulary(houses[0]) if vocabulary is None else tuple(vocabulary)
    names = action_names(vocab)
    known = set(vocab)
    scripts = [
        [names.index(a) for a in policy._script({"visible": [c for c in visible(h, v) if c in known]})]
        for h in houses
        for v in range(h.n_viewpoints)
    ]
    longest = max(len(s) for s in scripts)
    closing = names.index("closing")
    table = np.full((len(scripts), longest), closing, dtype=np.int64)
    for v, s in enumerate(scripts):
        table[v, : len(s)] = s
    return table, np.array([len(s) for s in scripts], dtype=np.int64)
