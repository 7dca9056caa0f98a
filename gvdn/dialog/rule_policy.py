"""The rule-based dialog (RBD) of the baselines: when to ask, and what to say.

After Nguyen et al.'s VNLA and HANNA, help is always on and follows a predefined pattern.

* **Trigger** (`RuleTrigger`): start a dialog whenever no advised actions are pending and the
  robot has not yet asked at its current viewpoint (HANNA's ``already_asked``), the episode's
  first step included (VNLA's ``ask_first``).
* **Script** (`RuleDialogPolicy`): ``greeting``; then ``inform`` the objects the run's
  perception sees (``info["visible"]``) one per turn, largest on-screen box first; then, if the
  operator still has several rooms in mind, ``request_next_act``; then ``thanks``; then
  ``closing``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray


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


@dataclass
class RuleTrigger:
    """When the RBD baselines start a dialog (policy side: the env only offers the action)."""

    ask_first: bool = True
    """ask on the episode's first step (VNLA's ask_first); False only skips that step, so the
    robot may still ask at its start viewpoint later"""
    once_per_viewpoint: bool = True
    """ask at most once at each viewpoint (HANNA's already_asked)"""
    max_dialogs: int | None = None
    """cap on dialogs per episode (None: no cap)"""
    _asked: set[str] = field(default_factory=set, repr=False)
    _dialogs: int = field(default=0, repr=False)
    _steps: int = field(default=0, repr=False)

    def reset(self) -> None:
        """Forget the previous episode."""
        self._asked.clear()
        self._dialogs = 0
        self._steps = 0

    def should_ask(self, viewpoint: str, commands_pending: bool) -> bool:
        """Whether to start a dialog now; call once per central decision."""
        first = self._steps == 0
        self._steps += 1
        if commands_pending or (first and not self.ask_first):
            return False
        if self.max_dialogs is not None and self._dialogs >= self.max_dialogs:
            return False
        if self.once_per_viewpoint and viewpoint in self._asked:
            return False
        self._asked.add(viewpoint)
        self._dialogs += 1
        return True
