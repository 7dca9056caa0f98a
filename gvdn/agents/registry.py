"""Which class plays each role, by name: the only place that knows the algorithms.

`CENTRAL` maps a method's central algorithm (`MethodSpec.central`) to a builder, `DIALOG` its
dialog kind (`MethodSpec.dialog`). A builder gets the algorithm's config section, the sizes and
the group's seeds, and returns an `Agent`. A new central algorithm is one file (its config
dataclass and agent class) and one entry here; the training loop and the evaluation need no
change. Its config section is read from the experiment config's attribute named in the entry
(its defaults when the experiment config has no such attribute).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gvdn.agents.a2c import A2CConfig, A2CGroup
from gvdn.agents.base import Agent
from gvdn.agents.dqn import ActionMask, DQNConfig, DQNGroup, NewInformsMask, TiedInforms
from gvdn.dialog.acts import ROBOT_ACTS, SLOTLESS_ROBOT_ACTS
from gvdn.dialog.state import StateLayout


@dataclass(frozen=True)
class CentralEntry:
    """How to build one central algorithm."""

    config_field: str
    """the experiment config's attribute holding this algorithm's hyper-parameters"""
    config_type: type
    build: Callable[[int, int, Any, list[int]], Agent]
    """``build(obs_dim, n_actions, config, seeds)``"""


CENTRAL: dict[str, CentralEntry] = {
    "dqn": CentralEntry("dqn", DQNConfig, lambda d, n, c, s: DQNGroup(d, n, c, s)),
    "a2c": CentralEntry("a2c", A2CConfig, lambda d, n, c, s: A2CGroup(d, n, c, s)),
}


def central_config(name: str, experiment: Any) -> Any:
    """The hyper-parameters of central algorithm ``name`` in an experiment config."""
    entry = CENTRAL[name]
    return getattr(experiment, entry.config_field, None) or entry.config_type()


def build_central(name: str, experiment: Any, obs_dim: int, n_actions: int, seeds: list[int]) -> Agent:
    """The central agent of algorithm ``name`` for a group of seeds."""
    return CENTRAL[name].build(obs_dim, n_actions, central_config(name, experiment), seeds)


def build_learned_dialog(config: DQNConfig, state_dim: int, n_actions: int, seeds: list[int]) -> Agent:
    """The dialog DQN of paper A.2: its target network follows dialogs, not episodes; with
    ``inform_seen_only`` its informs are masked to the objects the state says it sees."""
    mask: ActionMask | NewInformsMask | None = None
    tied: TiedInforms | None = None
    largest = getattr(config, "largest_informs", 0)
    if getattr(config, "new_informs_only", False) or largest > 0:
        first = len(SLOTLESS_ROBOT_ACTS)
        layout = StateLayout(n_actions - first, _max_turns(state_dim, n_actions - first))
        mask = NewInformsMask(first, n_actions - first, layout.informed, layout.objs, layout.turn,
                              ROBOT_ACTS.index("greeting"), ROBOT_ACTS.index("closing"), largest)  # fmt: skip
        if getattr(config, "tied_informs", False):
            tied = TiedInforms(mask)
    elif getattr(config, "inform_seen_only", False):
        first = len(SLOTLESS_ROBOT_ACTS)
        layout = StateLayout(n_actions - first, _max_turns(state_dim, n_actions - first))
        mask = ActionMask(first, layout.objs, n_actions - first)
    return DQNGroup(state_dim, n_actions, config, seeds, sync_on="dialogs", log_prefix="dialog_",
                    action_mask=mask, tied=tied)  # fmt: skip


def _max_turns(state_dim: int, n_categories: int) -> int:
    """The turn one-hot's size of a dialog state (`gvdn.dialog.state.StateLayout`)."""
    return state_dim - StateLayout(n_categories, 0).dim
