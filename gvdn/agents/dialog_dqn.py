"""The dialog agent's DQN config: the paper's numbers, plus TC-Bot's way of training it.

The paper trains its dialog DQN (A.2: 60 hidden units, γ 0.9, replay 8000, minibatches of 16,
lr 1e-4, RMSProp, target every 200 dialogs) with TC-Bot. TC-Bot's ``run.py`` does not start
that DQN from nothing: by default (``--warm_start 1``) it first fills the replay pool with
dialogs of its rule policy, and whenever a simulation epoch sets a new best success rate of at
least ``--success_rate_threshold`` (0.30) it empties the pool and refills it with the current
policy's dialogs. `DialogDQNConfig` holds both as options, off by default so that the paper's
methods keep the paper's numbers; `gvdn.experiments.dialog_schedule` plays them and
``docs/dialog.md`` §10 says how they map onto the paper's loop.
"""

from __future__ import annotations

from dataclasses import dataclass

from gvdn.agents.hyperparameters import DQNConfig
from gvdn.errors import ConfigError


@dataclass(frozen=True)
class DialogDQNConfig(DQNConfig):
    """A dialog DQN: `DQNConfig`'s hyper-parameters with the defaults of paper A.2 (the one
    place they live), and TC-Bot's warm start and refresh."""

    hidden: int = 60
    """hidden units (A.2: 60 for the dialog DQN)"""
    lr: float = 1e-4
    """RMSProp learning rate (A.2)"""
    batch_size: int = 16
    """minibatch size (A.2)"""
    steps_per_frame: float = 0.5
    """gradient steps per navigation frame, over the dialogs' turns"""
    max_gradient_steps: int = 20
    """at most this many gradient steps per update"""
    learning_starts: int = 100
    """turns in the replay before the first update"""

    warm_start_dialogs: int = 0
    """before any training, this many dialogs of the RBD script from the run's own start-pose
    distribution fill the replay buffer, stopping before the first that no longer fits
    (TC-Bot ``--warm_start 1 --warm_start_epochs N``); they cost no navigation frames and are
    not counted as collected turns. 0 = off (the paper's methods)"""
    warm_start_steps: int = 0
    """minibatch steps on the warm-started buffer before the first turn of the agent's own
    (TC-Bot trains on its whole pool after its first epoch; 0 = none)"""
    refresh_every_dialogs: int = 0
    """TC-Bot's replay refresh: after every this many training dialogs of a seed, a simulation
    epoch of ``refresh_dialogs`` greedy dialogs from the run's start poses; when its success
    rate is at least the best so far and at least ``refresh_threshold``, the buffer is emptied
    and refilled with one more such epoch. 0 = off"""
    refresh_dialogs: int = 100
    """dialogs of a simulation epoch (TC-Bot ``--simulation_epoch_size``; its README uses 100)"""
    refresh_threshold: float = 0.3
    """success rate a refresh needs at least (TC-Bot ``--success_rate_threshold``, 0.30)"""
    inform_seen_only: bool = False
    """the robot informs only objects it sees (the paper: "the inform action is to tell the
    operator objects which the robot has seen"): an ``inform`` of a category outside the
    state's Objs is masked out of the agent's choices and of its TD targets. Off: every
    feasible act in every state, as the paper's 42 output units (the operator cannot check,
    so a policy may name an object of its room that it infers rather than sees)"""
    new_informs_only: bool = False
    """ours (docs/dialog.md §11): the robot says only what adds to the dialog, a greeting to
    open it, an ``inform`` of a seen object not yet informed in it, or ``closing``
    (`gvdn.agents.dqn.NewInformsMask`; implies ``inform_seen_only``). It keeps a greedy
    dialog from repeating sentences a person already answered with a request for more"""
    largest_informs: int = 0
    """ours (docs/experiments.md, issue 29): when > 0, an ``inform`` only of one of the this
    many largest seen objects (largest box on screen, as the RBD script orders them) not yet
    informed in the dialog, and the state's Objs hold each seen object's size rank
    (``1 / (1 + rank)``) instead of 1, so that what the agent learns of an inform's size
    carries over to objects and houses it never trained on (implies ``new_informs_only``).
    0 = off"""
    tied_informs: bool = False
    """ours (docs/experiments.md, issue 29): one Q output for every ``inform`` instead of one
    per category (`gvdn.agents.dqn.TiedInforms`), so that with ``largest_informs = 1`` the
    agent learns the value of "inform the largest object not yet informed" once for every
    category and house; needs ``largest_informs = 1``"""

    def __post_init__(self) -> None:
        parent = getattr(super(), "__post_init__", None)
        if parent is not None:
            parent()
        for name in ("warm_start_dialogs", "warm_start_steps", "refresh_every_dialogs", "largest_informs"):
            if getattr(self, name) < 0:
                raise ConfigError(f"dialog_dqn.{name} must be >= 0, got {getattr(self, name)}")
        if self.tied_informs and self.largest_informs != 1:
            raise ConfigError(
                f"dialog_dqn.tied_informs needs largest_informs = 1, got {self.largest_informs}"
            )
        if self.refresh_dialogs < 1:
            raise ConfigError(f"dialog_dqn.refresh_dialogs must be >= 1, got {self.refresh_dialogs}")
        if not 0.0 <= self.refresh_threshold <= 1.0:
            raise ConfigError(
                f"dialog_dqn.refresh_threshold must be in [0, 1], got {self.refresh_threshold}"
            )

    @property
    def warm_starts(self) -> bool:
        """Whether the buffer is filled with script dialogs first."""
        return self.warm_start_dialogs > 0

    @property
    def refreshes(self) -> bool:
        """Whether the replay refresh is on."""
        return self.refresh_every_dialogs > 0
