"""Who plays the robot in an operator episode: the interface and the rule-based robot.

A `Robot` is what the server offers (one per ``--robot``, plus ``rule``); for every episode it
makes a `RobotPlayer` that decides the robot's central actions and dialog acts. Both methods
are coroutines so that a person at the terminal (`gvdn.cli.terminal_robot`) can take their time
while other episodes go on. The operator's commands are not the player's business: the episode
executes them first (paper Eq. 3) and asks the player only when none is pending.

The ``rule`` robot is the RBD baselines' dialog (docs/design.md §5) on a documented navigation policy:

* **when to ask**: `RuleTrigger` with its defaults — on the first step, and whenever no command
  is pending at a viewpoint where it has not asked yet in this episode;
* **what to say**: `RuleDialogPolicy` — greeting, the visible objects largest first,
  request_next_act, thanks, closing;
* **how to move otherwise**: a uniformly random locomotive action (a seeded random walk, the
  reference policy of docs/design.md §7), so that every bit of progress comes from the operator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from gvdn.dialog.rule_policy import RuleDialogPolicy, RuleTrigger
from gvdn.dialog.session import DialogSession
from gvdn.errors import GvdnError
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import ACTION_NOISE, DIALOG_ACTION, N_MOVES
from gvdn.world.perception import DEFAULT_PERCEPTION, Perception
from gvdn.world.task import MAX_STEPS, Target, choose_targets

DIALOG = DIALOG_ACTION
"""the central action that starts a dialog (`gvdn.world.navigation.DIALOG_ACTION`)"""


class Busy(GvdnError):
    """The robot cannot play another episode now (a terminal plays one at a time)."""


class RobotGone(GvdnError):
    """The robot stopped playing (the terminal's input ended)."""


class RobotPlayer(Protocol):
    """The robot of one episode."""

    async def decide(self, pose: int) -> int:
        """The next central action at ``pose``: a move (0..4) or `DIALOG`."""
        ...

    async def say(self, session: DialogSession) -> int:
        """The next dialog act, an index into ``session.action_names``."""
        ...

    def hear(self, event: dict[str, Any]) -> None:
        """Told what happened (operator messages, executed commands, each central step's
        ``moved`` with its poses and dialog, the end); may ignore it."""
        ...


class Robot(Protocol):
    """A kind of robot the server offers."""

    name: str
    """how the API names it (``rule``, ``terminal`` or the run directory's name)"""
    house: House | None
    """the only house it can play in, or None for any"""
    noise: float
    max_steps: int
    perception: Perception
    """what the robot sees (its Objs when it talks)"""
    objs_by_size: bool
    """its dialog reads Objs graded by size rank (`gvdn.dialog.state.DialogState`)"""

    def describe(self) -> dict[str, Any]:
        """Who plays the robot, for the log and ``GET /api/info``."""
        ...

    def targets(self, house: House) -> list[Target]:
        """The targets it can look for in ``house``."""
        ...

    def player(self, house: House, target: Target, start_pose: int, seed: int) -> RobotPlayer:
        """A fresh robot for one episode (raises `ConfigError` if it cannot play one now)."""
        ...


@dataclass
class RulePlayer:
    """RBD trigger and script, random walk in between (module docstring)."""

    house: House
    rng: np.random.Generator
    script: RuleDialogPolicy = field(default_factory=RuleDialogPolicy)

    def __post_init__(self) -> None:
        self.trigger = RuleTrigger(1, self.house.n_viewpoints)

    async def decide(self, pose: int) -> int:
        """Ask if the trigger fires, else a random move."""
        if self.trigger.fire(np.array([pose // N_VIEWS]), np.zeros(1, dtype=bool))[0]:
            return DIALOG
        return int(self.rng.integers(N_MOVES))

    async def say(self, session: DialogSession) -> int:
        """The script's next act."""
        return self.script(session.observation(), session.info())

    def hear(self, event: dict[str, Any]) -> None:
        """The rule robot needs no telling."""


class RuleRobot:
    """The rule-based robot, in any house."""

    name = "rule"
    house: House | None = None
    noise = ACTION_NOISE
    max_steps = MAX_STEPS
    perception = DEFAULT_PERCEPTION
    objs_by_size = False

    def describe(self) -> dict[str, Any]:
        """For the log."""
        return {
            "kind": "rule",
            "name": self.name,
            "dialog": "RBD script (greeting, visible objects largest first, request_next_act, "
            "thanks, closing)",
            "trigger": "RBD: first step, then once per viewpoint when no command is pending",
            "navigation": "uniformly random locomotive action (seeded)",
        }

    def targets(self, house: House) -> list[Target]:
        """The house's default targets."""
        return choose_targets(house)

    def player(self, house: House, target: Target, start_pose: int, seed: int) -> RulePlayer:
        """A rule robot with its own random walk."""
        return RulePlayer(house, np.random.default_rng(seed))
