"""Decision makers: DQN and A2C central agents, the dialog DQN, the RBD script, the hierarchy.

Every agent has the one interface of `gvdn.agents.base.Agent` and holds a group of seeds;
`gvdn.agents.registry` says which class plays which role. The only package that imports torch.
"""

from __future__ import annotations

from gvdn.agents.a2c import A2CConfig, A2CGroup
from gvdn.agents.base import Agent, Transitions
from gvdn.agents.dqn import DQNConfig, DQNGroup
from gvdn.agents.hierarchy import Coordinator
from gvdn.agents.rule_dialog import RuleDialogAgent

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
