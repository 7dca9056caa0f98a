"""The GVDN tasks in Gymnasium's API: `gvdn/Navigation-v0` and `gvdn/Dialog-v0`."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from gvdn.envs.dialog import DialogEnv
from gvdn.envs.navigation_env import DIALOG_ACTION, NavigationEnv
from gvdn.envs.rewards import NavigationRewards
from gvdn.envs.vector import NavigationVectorEnv
from gvdn.envs.wrappers import AskByRule, FollowCommands

ENV_IDS = ("gvdn/Navigation-v0", "gvdn/Dialog-v0")


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent; called by ``import gvdn``).

    ``gymnasium.make_vec("gvdn/Navigation-v0", num_envs=N)`` (or with
    ``vectorization_mode="vector_entry_point"``) builds `NavigationVectorEnv`, the batched
    simulator in the vector API. The 50-step limit is counted by the navigation env itself (the −5 failure reward arrives
    on the truncating step), so no ``TimeLimit`` wrapper is added.
    """
    if "gvdn/Navigation-v0" not in registry:
        register(
            id="gvdn/Navigation-v0",
            entry_point="gvdn.envs.navigation_env:NavigationEnv",
            vector_entry_point="gvdn.envs.vector:NavigationVectorEnv",
        )
    if "gvdn/Dialog-v0" not in registry:
        register(id="gvdn/Dialog-v0", entry_point="gvdn.envs.dialog:DialogEnv")


__all__ = [
    "DIALOG_ACTION",
    "ENV_IDS",
    "AskByRule",
    "DialogEnv",
    "FollowCommands",
    "NavigationEnv",
    "NavigationRewards",
    "NavigationVectorEnv",
    "register_envs",
]
