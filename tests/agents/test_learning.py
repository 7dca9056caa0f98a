"""Learning actually happens: DQN and A2C solve a small procedural house, and the dialog DQN
learns to beat the rule-based dialog where informing the largest object misleads."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gvdn.agents.base import Agent
from gvdn.agents.dqn import DQNConfig
from gvdn.agents.hierarchy import DIALOG, Coordinator
from gvdn.agents.registry import build_learned_dialog
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.dialog.acts import robot_actions
from gvdn.dialog.state import state_dim
from gvdn.envs.batched import BatchedNavigation
from gvdn.experiments.config import build_config
from gvdn.experiments.training import GroupTrainer
from gvdn.world.features import feature_table
from gvdn.world.house import House
from gvdn.world.task import make_target
from gvdn.dialog.vocabulary import dialog_vocabulary

SMALL_HOUSE = "procedural-1-1x2x2"
"""4 viewpoints, 144 poses, 4 targets; the uniformly random policy succeeds about 20 %"""


def _train(method: str, frames: int, n_envs: int = 10, **sections: dict[str, object]) -> GroupTrainer:
    config = build_config(
        method=method, house=SMALL_HOUSE, frames=frames, eval_every=1000, n_envs=n_envs
    )
    for name, changes in sections.items():
        config = dataclasses.replace(
            config, **{name: dataclasses.replace(getattr(config, name), **changes)}
        )
    trainer = GroupTrainer([config])
    while trainer.frames < frames:
        trainer.train_step()
    return trainer


@pytest.mark.slow
def test_dqn_solves_a_small_house() -> None:
    """Budget: 50 000 frames; target network every 20 episodes, updates every 10 with one
    minibatch of 128 per 4 frames."""
    dqn = {"target_every_episodes": 20, "update_every_episodes": 10, "eps_decay_fraction": 0.5,
           "steps_per_frame": 0.25, "batch_size": 128}  # fmt: skip
    trainer = _train("nav-dqn", 50_000, dqn=dqn)
    assert trainer.evaluate(200).success_rate >= 0.9


@pytest.mark.slow
def test_a2c_solves_a_small_house() -> None:
    """Budget: 150 000 frames with 20 robots at A2C's learning rate 1e-3."""
    trainer = _train("nav-a2c", 150_000, n_envs=20, a2c={"lr": 1e-3})
    assert trainer.evaluate(200).success_rate >= 0.9


def _dialog_success(coord: Coordinator, explore: bool, learn: bool) -> float:
    actions = np.full(coord.envs.n_envs, DIALOG)
    return float(coord.talk(actions, explore, 0.5, learn).success.mean())


def _coordinator(envs: BatchedNavigation, dialog: Agent) -> Coordinator:
    return Coordinator(envs, RuleDialogAgent(envs.house, 1), dialog)


def test_dialog_dqn_beats_the_rule_based_dialog(door_house: House) -> None:
    """From vp1 of ``door_house`` the living room's lamp, seen through the door, has a larger
    box than the kitchen's sink: the rule script (largest box first, after the uninformative
    chair) names the lamp and misleads; a learned dialog can name the sink instead.

    Annotated perception: door_house's boxes are the hand-worked case (objects within 4 m).
    By line of sight (8 m) every viewpoint of this two-room house sees all four categories,
    so the multi-hot Objs of the dialog state is the same everywhere and no dialog policy can
    tell the rooms apart from it (docs/perception.md)."""
    house = door_house
    target = make_target(house, "clock")
    envs = BatchedNavigation(house, [target], feature_table(house, perception="annotated"),
                             house.n_poses, seed=0, perception="annotated")  # fmt: skip
    envs.set_episodes(np.zeros(house.n_poses, dtype=np.int64), np.arange(house.n_poses))
    rule = _dialog_success(_coordinator(envs, RuleDialogAgent(house, 1, perception="annotated")),
                           explore=False, learn=False)  # fmt: skip
    config = DQNConfig(hidden=60, lr=1e-3, batch_size=16, learning_starts=50, gradient_steps=20,
                       update_every_episodes=1, target_every_episodes=200, eps_decay_fraction=1.0)  # fmt: skip
    dim = state_dim(len(dialog_vocabulary(house)))
    agent = build_learned_dialog(config, dim, len(robot_actions(dialog_vocabulary(house))), [0])
    coord = _coordinator(envs, agent)
    for i in range(300):
        coord.talk(np.full(envs.n_envs, DIALOG), True, i / 300, learn=True)
        agent.end_episodes(np.array([1]), np.array([envs.n_envs]))
        agent.update()
    learned = _dialog_success(coord, explore=False, learn=False)
    print(f"dialog success over every pose: rule {rule:.3f}, learned {learned:.3f}")
    assert rule < 0.85
    assert learned > rule + 0.1
