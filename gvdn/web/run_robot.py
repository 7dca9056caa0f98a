"""A trained run as the robot: the ONE module of `gvdn.web` that reads run directories.

It loads a run's policy (`gvdn.experiments.policies.load_policy`: its acting networks, nothing
of training) and plays them greedily,
as an evaluation does: the central policy picks a move or a dialog activation (GVDN runs) or
the RBD trigger starts dialogs and the central policy moves (nav-rbd runs); the run's dialog
agent (the learned dialog DQN, or the rule script for nav-rbd runs) chooses the dialog acts.
The operator's commands are executed by the episode before the robot is asked (Eq. 3), as the
run's `Coordinator` does. Runs without dialog (nav-dqn, nav-a2c) cannot ask: `ConfigError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gvdn.agents.dqn import reads_size_rank
from gvdn.agents.memory import DialogMemory
from gvdn.dialog.rule_policy import RuleTrigger
from gvdn.dialog.session import DialogSession
from gvdn.dialog.visible import DialogHelp
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.commands import decide
from gvdn.errors import ConfigError
from gvdn.experiments.policies import load_policy
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import Target


class RunRobot:
    """The robot of a trained run (module docstring)."""

    def __init__(self, run_dir: str | Path) -> None:
        run_dir = Path(run_dir)
        self.policy = t = load_policy(run_dir)
        config = t.config
        if config.spec.dialog == "none":
            raise ConfigError(
                f"{run_dir} is a {config.method} run: its robot cannot ask for help "
                "(no dialog); use a gvdn-* or nav-rbd-* run, or --robot rule"
            )
        self.run_dir = run_dir
        self.name = run_dir.resolve().name
        self.house: House | None = t.house
        self.noise = float(config.task.noise)
        self.max_steps = int(config.task.max_steps)
        self.perception = config.task.perception
        self.objs_by_size = reads_size_rank(t.dialog_agent)
        self.vocabulary_rule = config.operator.vocabulary
        """what the run's dialog can say (`gvdn.dialog.vocabulary`; runs before the objects rule: reverie)"""
        self.method = config.method
        self.memory = bool(config.spec.memory)
        """a ``+memory`` run: its central agent sees the episode's `DialogMemory`"""
        self._rule_trigger = config.spec.dialog == "rule"
        self._envs = BatchedNavigation(
            t.house, t.targets, t.visual, 1, noise=0.0
        )  # observations only

    def describe(self) -> dict[str, Any]:
        """For the log."""
        return {
            "kind": "run",
            "name": self.name,
            "run_dir": str(self.run_dir.resolve()),
            "method": self.method,
            "frames": int(self.policy.frames),
            "seed": int(self.policy.config.seed),
            "dialog": "rule script" if self._rule_trigger else "learned dialog DQN (greedy)",
            "navigation": "central policy (greedy)",
        }

    def targets(self, house: House) -> list[Target]:
        """The run's targets."""
        return list(self.policy.targets)

    def player(self, house: House, target: Target, start_pose: int, seed: int) -> RunPlayer:
        """A robot for one episode (the trigger's memory is per episode)."""
        index = next(i for i, t in enumerate(self.policy.targets) if t is target)
        trigger = None
        if self._rule_trigger:
            trigger = RuleTrigger(1, house.n_viewpoints, self.policy.config.trigger)
        return RunPlayer(self, index, trigger)


class RunPlayer:
    """Greedy central and dialog policies of a run for one episode; a ``+memory`` run's
    `DialogMemory` is kept from the episode's ``moved`` events (every central step, commands
    and dialogs included), as the hierarchy keeps it (`gvdn.agents.hierarchy.Coordinator`)."""

    def __init__(self, robot: RunRobot, target_index: int, trigger: RuleTrigger | None) -> None:
        self.robot = robot
        self.target_index = target_index
        self.trigger = trigger
        self.memory = (DialogMemory(1, robot._envs.world.n_viewpoints, robot.max_steps) if robot.memory
                       else None)  # fmt: skip
        self.help = DialogHelp(1, robot.policy.config.trigger.help)

    async def decide(self, pose: int) -> int:
        """The RBD trigger (nav-rbd runs), else the central policy's greedy action: the
        hierarchy's choice (`gvdn.envs.commands.decide`; the episode has executed any pending
        command before asking)."""
        envs = self.robot._envs
        envs.set_episodes(np.array([self.target_index]), np.array([pose]))
        obs = envs.observations()
        if self.memory is not None:
            obs = self.memory.augment(obs, np.array([pose // N_VIEWS]))
        policy = np.array([self.robot.policy.act(obs[0])])
        actions, _, _ = decide(policy, None, self.trigger, np.array([pose // N_VIEWS]),
                               pending=np.zeros(1, dtype=bool))  # fmt: skip
        return int(actions[0])

    async def say(self, session: DialogSession) -> int:
        """The run's dialog agent, greedy."""
        context = {"viewpoints": np.array([session.operator.robot_pose // N_VIEWS]),
                   "turns": np.array([session.state.turn])}  # fmt: skip
        return self.robot.policy.say(session.observation(), context=context)

    def hear(self, event: dict[str, Any]) -> None:
        """Each central step: whether its dialog helped, as the robot can tell (`DialogHelp`:
        commands, and whether they could be executed), for the ask-again trigger and a
        ``+memory`` run's memory, as the hierarchy keeps them (`gvdn.agents.hierarchy`)."""
        if event.get("event") != "moved":
            return
        before, after = np.array([event["before"]]), np.array([event["after"]])
        asked = np.array([bool(event["dialog"])])
        helped = self.help.after_dialog(asked, np.array([int(event["commands"])]), before // N_VIEWS)
        failed_rows, failed_at = self.help.after_move(np.array([bool(event["commanded"])]), before, after)
        if self.trigger is not None:
            self.trigger.helped(helped, before // N_VIEWS)
            self.trigger.failed(failed_rows, failed_at)
        if self.memory is not None:
            self.memory.record(before // N_VIEWS, after // N_VIEWS, asked, helped)
            self.memory.mark_failed(failed_rows, failed_at)
