"""The training loop of the paper's Algorithms 1–2 for a group of seeds (docs/design.md §11).

`GroupTrainer` trains the seeds of one (method, house) config in one process: the robots of
every seed are one `BatchedNavigation` (each seed its own streams), the agents hold every
seed's networks stacked, and the loop only calls the `Agent` interface (`act`, `observe`,
`end_episodes`, `update`). A single run is a group of one. Per seed, everything random comes
from generators spawned from that seed alone, and the batched arithmetic rounds a seed's
products alike in any group (`gvdn.agents.torch_setup`), so a seed's numbers do not depend on
the group.

Jobs, each in its own place: agents are built by `gvdn.agents.registry`, episodes follow
`gvdn.envs.rules`, dialogs are played by the `Coordinator`, evaluation is
`gvdn.experiments.evaluation.run_episodes`, metric rows are `metric_row`, and run directories
and checkpoints are `gvdn.experiments.runner`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import Agent, Logs, Transitions
from gvdn.agents.dqn import reads_size_rank
from gvdn.agents.hierarchy import Coordinator
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.agents.torch_setup import set_torch_determinism
from gvdn.dialog.session import OperatorFactory
from gvdn.envs.batched import BatchedNavigation
from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig, same_group, to_dict
from gvdn.experiments.dialog_schedule import DialogSchedule, OfflineDialogs
from gvdn.experiments.evaluation import EvalResult, evaluate_seeds, evaluation_set
from gvdn.experiments.houses import build_world
from gvdn.experiments.metrics import LEARNING_COLUMNS, total_cost
from gvdn.experiments.policies import build_agents
from gvdn.experiments.streams import dialog_streams, seed_streams
from gvdn.world.house import N_VIEWS
from gvdn.world.house_sets import expand_houses


@dataclass
class Window:
    """One seed's training statistics since its last evaluation."""

    dialogs: int = 0
    successful_dialogs: int = 0
    misled_dialogs: int = 0
    first_dialogs: int = 0
    """dialogs at a viewpoint where the robot had not asked before in its episode"""
    successful_first_dialogs: int = 0
    dialog_turns: int = 0
    episodes: int = 0
    successes: int = 0
    log_sums: dict[str, float] = field(default_factory=dict)
    log_counts: dict[str, int] = field(default_factory=dict)

    def add_logs(self, logs: Logs, i: int) -> None:
        """Add seed ``i``'s values of an update (NaN = no value)."""
        for key, values in logs.items():
            v = float(values[i])
            if v == v:
                self.log_sums[key] = self.log_sums.get(key, 0.0) + v
                self.log_counts[key] = self.log_counts.get(key, 0) + 1

    def log_means(self) -> dict[str, float | str]:
        """Mean of every learning column over the window ('' where nothing was logged)."""
        return {
            k: round(self.log_sums[k] / self.log_counts[k], 6) if self.log_counts.get(k) else ""
            for k in LEARNING_COLUMNS
        }

    def as_dict(self) -> dict[str, Any]:
        """Plain values for checkpoints."""
        return dict(self.__dict__)


class GroupTrainer:
    """A group of runs (one per seed) of one method and house, trained together."""

    def __init__(self, configs: Sequence[ExperimentConfig]) -> None:
        same_group(configs)
        set_torch_determinism()
        self.configs = list(configs)
        self.config = config = configs[0]
        spec = config.spec
        self.n_seeds = len(configs)
        self.world = build_world(config, expand_houses(config.house))
        streams = [seed_streams(c.seed) for c in configs]
        self.envs = BatchedNavigation(
            self.world, None, None, config.n_envs, noise=config.task.noise,
            rewards=config.rewards, max_steps=config.task.max_steps, seed=[s[0] for s in streams],
            perception=config.task.perception,
        )  # fmt: skip
        parts = build_agents(configs, self.world, self.envs.obs_dim)
        self.vocabulary = parts.vocabulary
        self.houses, self.house, self.targets, self.visual = parts.houses, parts.house, parts.targets, parts.visual
        self.central: Agent = parts.central
        self.dialog_agent: Agent | None = parts.dialog_agent
        self.learns_dialog = spec.dialog == "learned"
        hearing_seeds, offline_seeds = zip(*(dialog_streams(c.seed) for c in configs), strict=True)
        self.hearing: list[np.random.Generator] | None = (
            [np.random.default_rng(h) for h in hearing_seeds] if config.operator.mishears else None
        )
        """per seed, what the operator mishears (`gvdn.dialog.hearing`; None: no NLU errors)"""
        self.coordinator = Coordinator(
            self.envs, self.central, self.dialog_agent,
            trigger=config.trigger if spec.dialog == "rule" else None,
            operator=config.operator, dialog_rewards=config.dialog_rewards,
            vocabulary=self.vocabulary, hearing=self.hearing, memory=spec.memory,
            help_rule=config.trigger.help,
        )  # fmt: skip
        self.schedule: DialogSchedule | None = None
        """TC-Bot's warm start and replay refresh of the dialog DQN, when configured"""
        if self.learns_dialog and (config.dialog_dqn.warm_starts or config.dialog_dqn.refreshes):
            script = RuleDialogAgent(self.houses, self.n_seeds, config.rule_dialog,
                                     vocabulary=self.vocabulary, perception=config.task.perception)  # fmt: skip
            offline = OfflineDialogs(self.envs.rules, config.operator, config.dialog_rewards,
                                     self.vocabulary, config.task.perception,
                                     reads_size_rank(self.dialog_agent))  # fmt: skip
            self.schedule = DialogSchedule(config.dialog_dqn, self.dialog_agent, script, offline,
                                           list(offline_seeds), self.hearing)  # fmt: skip
        self.agents = [a for a in (self.central, self.dialog_agent) if a is not None]
        self.asked_at = np.zeros((self.envs.n_envs, self.world.n_viewpoints), dtype=bool)
        """per robot, the viewpoints where it asked in its episode (for the first-dialog counts)"""
        self.frames = 0
        """frames of each seed (they train in lockstep)"""
        self._none = np.zeros(self.n_seeds, dtype=np.int64)
        """no episodes or dialogs ended, per seed (read only)"""
        self.windows = [Window() for _ in configs]
        self.rows: list[list[dict[str, Any]]] = [[] for _ in configs]
        self.wall_seconds = 0.0
        self.eval_episodes = evaluation_set(self.world, config.eval_seed, config.eval_episodes)

    @property
    def progress(self) -> float:
        """Fraction of the frame budget used."""
        return self.frames / self.config.frames

    # -- training ------------------------------------------------------------------------------

    def train_step(self) -> None:
        """One batched step of every robot of every seed (Algorithm 1, lines 6–13), then the
        agents' due updates (lines 15–16)."""
        envs, coord, seeds = self.envs, self.coordinator, self.envs.stream
        if self.schedule is not None and self.frames == 0:
            self.schedule.warm_start()  # before the first frame; no frame is spent on it
        obs = coord.observation(envs.observations())
        step = coord.step(obs, explore=True, progress=self.progress, learn=self.learns_dialog)
        decision, actions, asked, outcome = step.decision, step.actions, step.asked, step.outcome
        rewards, terminated, truncated = step.rewards, step.terminated, step.truncated
        obs_poses = step.poses_before
        next_obs = coord.observation(envs.observations())
        self.central.observe(Transitions(
            seeds=seeds, obs=obs, actions=actions, rewards=rewards, next_obs=next_obs,
            terminated=terminated, truncated=truncated, learn=decision.learn,
            chosen=~decision.commanded,
        ))
        done = terminated | truncated
        ended_any = bool(done.any())
        if ended_any or outcome is not None:
            self._count(done, terminated, asked, outcome, obs_poses)
        if ended_any:
            ended = np.bincount(seeds[done], minlength=self.n_seeds)
            self.asked_at[done] = False
            envs.reset(done)
            coord.episodes_ended(done)
        else:
            ended = self._none
        dialogs = outcome.per_seed if outcome is not None else self._none
        self.frames += self.config.n_envs
        for agent in self.agents:
            agent.end_episodes(ended, dialogs)
            logs = agent.update()
            if logs:
                for i, w in enumerate(self.windows):
                    w.add_logs(logs, i)
        if self.schedule is not None and dialogs.any():
            self.schedule.dialogs_ended(dialogs, self.schedule.agent.dialogs, self.progress)

    def _count(self, done: NDArray[np.bool_], terminated: NDArray[np.bool_],
               asked: NDArray[np.bool_], outcome: Any, poses: NDArray[np.int64]) -> None:  # fmt: skip
        seeds, s = self.envs.stream, self.n_seeds
        episodes = np.bincount(seeds[done], minlength=s)
        successes = np.bincount(seeds[terminated], minlength=s)
        if outcome is not None:
            dialogs = np.bincount(seeds[asked], minlength=s)
            good = np.bincount(seeds[asked & outcome.success], minlength=s)
            misled = np.bincount(seeds[asked & outcome.misled], minlength=s)
            turns = np.bincount(seeds[asked], weights=outcome.turns[asked], minlength=s)
            robots, viewpoints = np.flatnonzero(asked), poses[asked] // N_VIEWS
            first = np.zeros_like(asked)
            first[robots] = ~self.asked_at[robots, viewpoints]
            self.asked_at[robots, viewpoints] = True
            firsts = np.bincount(seeds[first], minlength=s)
            good_firsts = np.bincount(seeds[first & outcome.success], minlength=s)
        for i, w in enumerate(self.windows):
            w.episodes += int(episodes[i])
            w.successes += int(successes[i])
            if outcome is not None:
                w.dialogs += int(dialogs[i])
                w.successful_dialogs += int(good[i])
                w.misled_dialogs += int(misled[i])
                w.dialog_turns += int(turns[i])
                w.first_dialogs += int(firsts[i])
                w.successful_first_dialogs += int(good_firsts[i])

    # -- evaluation ----------------------------------------------------------------------------

    def evaluate(
        self, n_episodes: int | None = None, operator: OperatorFactory | None = None
    ) -> EvalResult:
        """Greedy policies, noise on, the fixed evaluation set (`gvdn.experiments.evaluation.evaluate_seeds`)."""
        return evaluate_seeds(self.world, self.config, self.central, self.dialog_agent, self.eval_episodes,
                              n_seeds=self.n_seeds, progress=self.progress, vocabulary=self.vocabulary,
                              n_episodes=n_episodes, operator=operator)  # fmt: skip

    def record_evaluation(self) -> list[dict[str, Any]]:
        """Evaluate every seed and append one metrics row to each; return the new rows."""
        result = self.evaluate()
        out = []
        for i, w in enumerate(self.windows):
            out.append(metric_row(self.frames, result.seed(i, self.n_seeds), w, self.wall_seconds))
            self.rows[i].append(out[-1])
        self.windows = [Window() for _ in self.configs]
        return out

    # -- checkpoints ---------------------------------------------------------------------------

    def seed_states(self) -> list[dict[str, Any]]:
        """One checkpoint per seed: everything needed to continue it exactly, in any group."""
        agents = [a.state_dict() for a in self.agents]
        return [
            {
                "config": to_dict(c),
                "frames": self.frames,
                "window": self.windows[i].as_dict(),
                "rows": self.rows[i],
                "wall_seconds": self.wall_seconds,
                "envs": self.envs.state_dict(i),
                "coordinator": self.coordinator.state_dict(i),
                "agents": [states[i] for states in agents],
                "dialog_schedule": self.schedule.state_dict(i) if self.schedule else {},
                "asked_at": self.asked_at[self.envs.stream == i].copy(),
                "hearing": self.hearing[i].bit_generator.state if self.hearing else None,
            }
            for i, c in enumerate(self.configs)
        ]

    def load_seed_states(self, states: Sequence[dict[str, Any]]) -> None:
        """Restore every seed from `seed_states` dicts (all at the same frame)."""
        frames = {int(s["frames"]) for s in states}
        if len(frames) != 1:
            raise ConfigError(f"the seeds of a group must be at the same frame, got {sorted(frames)}")
        self.frames = frames.pop()
        self.wall_seconds = max(float(s["wall_seconds"]) for s in states)
        for i, state in enumerate(states):
            self.windows[i] = Window(**state["window"])
            self.rows[i] = [dict(row) for row in state["rows"]]
            self.envs.load_state_dict(i, state["envs"])
            self.coordinator.load_state_dict(i, state["coordinator"])
            if self.schedule is not None:
                self.schedule.load_state_dict(i, state.get("dialog_schedule") or {})
            if state.get("asked_at") is not None:
                self.asked_at[self.envs.stream == i] = np.asarray(state["asked_at"])
            if self.hearing is not None and state.get("hearing") is not None:
                self.hearing[i].bit_generator.state = state["hearing"]
        for k, agent in enumerate(self.agents):
            agent.load_state_dict([s["agents"][k] for s in states])


def metric_row(frames: int, ev: EvalResult, w: Window, wall_seconds: float) -> dict[str, Any]:
    """One metrics.csv row: an evaluation and the training window before it."""
    row = {
        "frames": frames,
        "success_rate": round(ev.success_rate, 6),
        "mean_reward": round(float(ev.reward.mean()), 6),
        "mean_cost": round(float(total_cost(ev.nav_steps, ev.dialog_turns).mean()), 6),
        "successful_dialogs_in_window": w.successful_dialogs,
        "dialogs_in_window": w.dialogs,
        "misled_dialogs_in_window": w.misled_dialogs,
        "mean_dialog_turns": round(w.dialog_turns / w.dialogs, 6) if w.dialogs else 0.0,
        "episodes_in_window": w.episodes,
        "dialogs_per_episode": round(w.dialogs / w.episodes, 6) if w.episodes else 0.0,
        "train_success_rate": round(w.successes / w.episodes, 6) if w.episodes else 0.0,
        "eval_dialogs_per_episode": round(float(ev.dialogs.mean()), 6),
        "first_dialogs_in_window": w.first_dialogs,
        "successful_first_dialogs_in_window": w.successful_first_dialogs,
        **{k: round(ev.mean(k), 6) for k in ("spl", "navigation_error_m", "oracle_success")},
    }
    row.update(w.log_means())
    row["wall_seconds"] = round(wall_seconds, 3)
    return row
