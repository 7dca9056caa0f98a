"""The dialog agent alone: its DQN trained on ``gvdn/Dialog-v0``, then probed at every viewpoint.

`gvdn dialog --train` runs this to study the dialog DQN without navigation: how the paper's
numbers, other hyper-parameters and TC-Bot's warm start (`gvdn.agents.dialog_dqn`) change what
it learns, against the RBD script and the ceiling (`gvdn.dialog.ceiling`), and against an
off-the-shelf DQN on the same environment (``benchmarks/bench_sb3_dialog.py``).

* The environment is ``gymnasium.make("gvdn/Dialog-v0")`` with the config's perception,
  targets, operator and dialog rewards; one dialog per episode, from a start pose drawn as
  navigation episodes are drawn (a target, then one of its start poses).
* The agent is the config's ``dialog_dqn`` (`DQNGroup`, one seed). Its schedule counts every
  dialog as a navigation episode would be counted in the paper's loop (an update every
  ``update_every_episodes`` dialogs, ``steps_per_frame`` minibatch steps per turn collected
  since) and ε decays over the turn budget. A turn that ends the dialog, by the operator or by
  the 20-turn limit, is stored as terminal, as in the navigation loop (the state holds the
  turn, so the limit is part of it).
* A warm start plays the RBD script's dialogs from the same start distribution first.
* Seeds: the run seed's streams, as a training run uses them (`seed_streams`,
  `dialog_streams`): the environment's draws, the agent's, the warm start's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from gvdn.agents.base import Agent, Transitions
from gvdn.agents.dqn import reads_size_rank
from gvdn.agents.registry import build_learned_dialog
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.agents.torch_setup import set_torch_determinism
from gvdn.dialog.ceiling import ceiling_dialogs
from gvdn.dialog.state import state_dim
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.envs.rules import EpisodeRules, World
from gvdn.experiments.config import ExperimentConfig
from gvdn.experiments.dialog_record import probe
from gvdn.experiments.dialog_schedule import DialogSchedule, OfflineDialogs
from gvdn.experiments.streams import dialog_streams, seed_streams
from gvdn.world.house import House
from gvdn.world.task import choose_targets


@dataclass
class DialogProblem:
    """One house's dialog task as a run config sets it up: targets, the probe's target."""

    house: House
    config: ExperimentConfig
    rules: EpisodeRules

    @classmethod
    def build(cls, house: House, config: ExperimentConfig) -> DialogProblem:
        """The house's targets by the config's rule, in a world without visual features."""
        targets = tuple(choose_targets(house, max_distance=config.task.max_start_distance,
                                       categories=list(config.task.targets) or None))  # fmt: skip
        no_features = np.zeros((house.n_poses, 0), dtype=np.float32)
        world = World((house,), (targets,), (no_features,))
        return cls(house, config, EpisodeRules(world))

    def env(self) -> gym.Env:
        """``gvdn/Dialog-v0`` for this house and config."""
        c = self.config
        return gym.make("gvdn/Dialog-v0", house=self.house, perception=c.task.perception,
                        targets=[t.category for t in self.rules.targets], operator=c.operator,
                        rewards=c.dialog_rewards, max_start_distance=c.task.max_start_distance,
                        objs_by_size=c.dialog_dqn.largest_informs > 0)  # fmt: skip

    @property
    def vocabulary(self) -> tuple[str, ...]:
        """What the robot can say: the config's rule over the house (`gvdn.dialog.vocabulary`)."""
        return dialog_vocabulary(self.house, self.config.operator.vocabulary)

    def probe(self, agent: Agent) -> dict[str, Any]:
        """Counts of probe viewpoints where ``agent``'s greedy dialog succeeded and misled,
        beside the script's and the ceiling's."""
        c, house = self.config, self.house
        args = (house, self.rules.targets, 0, c.operator, c.dialog_rewards, self.vocabulary, c.task.perception)
        policy = probe(agent, *args)
        script = probe(RuleDialogAgent(house, 1, c.rule_dialog, vocabulary=self.vocabulary,
                                       perception=c.task.perception), *args)  # fmt: skip
        best = ceiling_dialogs(house, self.rules.targets[0], c.task.perception, self.vocabulary)
        return {
            "viewpoints": len(policy),
            "success": sum(d["success"] for d in policy),
            "misled": sum(d["misled"] for d in policy),
            "script": {"success": sum(d["success"] for d in script),
                       "misled": sum(d["misled"] for d in script)},
            "ceiling": {"success": sum(b.success for b in best)},
            "unseen": sum(bool(d["unseen"]) for d in policy),
            "success_seen_only": sum(d["success"] and not d["unseen"] for d in policy),
        }  # fmt: skip


def train_dialog_alone(
    house: House,
    config: ExperimentConfig,
    turns: int,
    *,
    probe_at: tuple[int, ...] = (),
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Train the config's dialog DQN for ``turns`` turns on ``gvdn/Dialog-v0`` in ``house``
    and probe its greedy dialog (also after each of ``probe_at`` turns: ``"probes"``)."""
    set_torch_determinism()
    problem = DialogProblem.build(house, config)
    env = problem.env()
    n_actions = int(env.action_space.n)
    dqn = build_learned_dialog(config.dialog_dqn, state_dim(len(problem.vocabulary), config.operator.max_turns),
                               n_actions, [seed_streams(config.seed)[2]])  # fmt: skip
    hearing_seed, offline_seed = dialog_streams(config.seed)
    hearing = [np.random.default_rng(hearing_seed)] if config.operator.mishears else None
    script = RuleDialogAgent(house, 1, config.rule_dialog, vocabulary=problem.vocabulary,
                             perception=config.task.perception)  # fmt: skip
    offline = OfflineDialogs(problem.rules, config.operator, config.dialog_rewards, problem.vocabulary,
                             config.task.perception, reads_size_rank(dqn))  # fmt: skip
    schedule = DialogSchedule(config.dialog_dqn, dqn, script, offline, [offline_seed], hearing)
    schedule.warm_start()
    probes = []
    obs, _ = env.reset(seed=seed_streams(config.seed)[0])
    zero = np.zeros(1, dtype=np.int64)
    one = np.ones(1, dtype=np.int64)
    for t in range(1, turns + 1):
        action = dqn.act(obs[None], zero, True, (t - 1) / turns)
        next_obs, reward, terminated, truncated, _ = env.step(int(action[0]))
        done = bool(terminated or truncated)
        no = np.zeros(1, dtype=bool)
        dqn.observe(Transitions(seeds=zero, obs=obs[None], actions=action, rewards=np.array([reward]),
                                next_obs=next_obs[None], terminated=np.array([done]), truncated=no,
                                learn=~no, chosen=~no))  # fmt: skip
        obs = next_obs
        if done:
            dqn.end_episodes(one, one)
            dqn.update()
            schedule.dialogs_ended(one, dqn.dialogs, t / turns)
            obs, _ = env.reset()
        if t in probe_at:
            probes.append({"turns": t, **_short(problem.probe(dqn))})
        if progress is not None:
            progress(t)
    result = {"house": house.name, "turns": turns, "seed": config.seed, **problem.probe(dqn)}
    if probes:
        result["probes"] = probes
    result["dialogs"] = int(dqn.dialogs[0])
    result["warm_start"] = schedule.seeds[0].warm_start
    return result


def _short(counts: dict[str, Any]) -> dict[str, Any]:
    return {k: counts[k] for k in ("success", "misled", "unseen", "success_seen_only")}
