"""Decision makers: DQN and A2C central agents, the dialog DQN, the RBD script, the hierarchy.

Every agent has the one interface of `gvdn.agents.base.Agent` and holds a group of seeds;
`gvdn.agents.registry` says which class plays which role. The only package that imports torch
(its hyper-parameters, `gvdn.agents.hyperparameters`, do not: the classes load on first use).
"""

from __future__ import annotations

import importlib
from typing import Any

from gvdn.agents.hyperparameters import A2CConfig, DQNConfig

_LAZY = {
    "A2CGroup": "gvdn.agents.a2c",
    "Agent": "gvdn.agents.base",
    "Transitions": "gvdn.agents.base",
    "DQNGroup": "gvdn.agents.dqn",
    "Coordinator": "gvdn.agents.hierarchy",
    "RuleDialogAgent": "gvdn.agents.rule_dialog",
}
"""the names that need torch, imported on first use (PEP 562), so that reading a config
(`gvdn.agents.hyperparameters`) imports no torch"""


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "A2CConfig",
    "A2CGroup",
    "Agent",
    "Coordinator",
    "DQNConfig",
    "DQNGroup",
    "RuleDialogAgent",
    "Transitions",
]
