"""Learning actually happens: DQN and A2C solve a small procedural house, and the dialog DQN
learns to beat the rule-based dialog where informing the largest object misleads."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gvdn.agents.dqn import DQNAgent, DQNConfig
from gvdn.agents.hierarchy import LearnedDialogAgent, RuleDialogAgent, run_dialogs
from gvdn.dialog.acts import robot_actions
from gvdn.dialog.state import state_dim
from gvdn.envs.batched import BatchedNavigation
from gvdn.experiments.config import build_config
from gvdn.experiments.runner import Trainer
from gvdn.world.features import feature_table
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import make_target

SMALL_HOUSE = "procedural-1-1x2x2"
"""4 viewpoints, 144 poses, 4 targets; the uniformly random policy succeeds about 20 %"""


def _train(method: str, frames: int, n_envs: int = 10, **sections: dict[str, object]) -> Trainer:
    config = build_config(
        method=method, house=SMALL_HOUSE, frames=frames, eval_every=1000, n_envs=n_envs
    )
    for name, changes in sections.items():
        config = dataclasses.replace(
            config, **{name: dataclasses.replace(getattr(config, name), **changes)}
        )
    trainer = Trainer(config)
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


def _dialog_success(
    house: House, agent: object, envs: BatchedNavigation, explore: bool, record: bool
) -> float:
    robots = np.arange(envs.n_envs)
    return float(run_dialogs(envs, robots, agent, explore, record).success.mean())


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
    envs = BatchedNavigation(
        house,
        [target],
        feature_table(house, perception="annotated"),
        house.n_viewpoints * N_VIEWS,
        seed=0,
        perception="annotated",
    )
    every_pose = np.arange(house.n_poses)
    envs.set_episodes(np.zeros(house.n_poses, dtype=np.int64), every_pose)
    rule = _dialog_success(house, RuleDialogAgent(), envs, explore=False, record=False)
    config = DQNConfig(
        hidden=60, lr=1e-3, batch_size=16, learning_starts=50, target_every_episodes=200
    )
    dim = state_dim(len(house.vocabulary))
    agent = LearnedDialogAgent(DQNAgent(dim, len(robot_actions(house.vocabulary)), config, seed=0))
    for i in range(300):
        agent.progress = i / 300
        _dialog_success(house, agent, envs, explore=True, record=True)
        agent.dqn.update(20)
    learned = _dialog_success(house, agent, envs, explore=False, record=False)
    print(f"dialog success over every pose: rule {rule:.3f}, learned {learned:.3f}")
    assert rule < 0.85
    assert learned > rule + 0.1
