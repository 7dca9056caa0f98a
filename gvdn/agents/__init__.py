"""Decision makers: DQN and A2C central agents, the dialog DQN and the hierarchy.

The only package that imports torch.
"""

from __future__ import annotations

from gvdn.agents.a2c import A2CAgent, A2CConfig
from gvdn.agents.dqn import DQNAgent, DQNConfig
from gvdn.agents.hierarchy import Coordinator, LearnedDialogAgent, RuleDialogAgent, TriggerConfig

__all__ = [
    "A2CAgent",
    "A2CConfig",
    "Coordinator",
    "DQNAgent",
    "DQNConfig",
    "LearnedDialogAgent",
    "RuleDialogAgent",
    "TriggerConfig",
]
