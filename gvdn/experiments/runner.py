"""The training loop (paper Algorithms 1–2), periodic evaluation, checkpoints and resume.

A run directory holds ``config.toml`` (the resolved config), ``metrics.csv`` (one row per
evaluation, rewritten atomically), ``checkpoint.pt`` (everything needed to continue: networks,
optimizers, replay buffers, RNG states, robots' episodes, counters and the metrics so far;
written atomically at every evaluation) and ``done`` once the run is complete. Running the same
command again resumes from the checkpoint and produces the same numbers as an uninterrupted
run: every random draw comes from generators seeded by the config and saved in checkpoints.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from gvdn.agents.a2c import A2CAgent, Rollout
from gvdn.agents.dqn import DQNAgent
from gvdn.agents.hierarchy import (
    DIALOG,
    Coordinator,
    DialogAgent,
    LearnedDialogAgent,
    RuleDialogAgent,
    StepDecision,
)
from gvdn.agents.networks import set_torch_determinism
from gvdn.dialog.acts import robot_actions
from gvdn.dialog.state import state_dim
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.setup import resolve_house
from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig, dumps_toml, saved_config, to_dict
from gvdn.experiments.metrics import METRIC_COLUMNS, total_cost
from gvdn.experiments.storage import atomic_write_text, load_torch, read_csv, save_torch, write_csv
from gvdn.experiments.tensorboard import TensorBoardLog
from gvdn.world.features import feature_table
from gvdn.world.house import House
from gvdn.world.navigation import N_MOVES
from gvdn.world.task import Target, choose_targets

log = logging.getLogger(__name__)

CONFIG_FILE = "config.toml"
METRICS_FILE = "metrics.csv"
CHECKPOINT_FILE = "checkpoint.pt"
DONE_FILE = "done"


@dataclass
class Window:
    """Training statistics since the last evaluation."""

    dialogs: int = 0
    successful_dialogs: int = 0
    dialog_turns: int = 0
    episodes: int = 0
    successes: int = 0

    def as_dict(self) -> dict[str, int]:
        """Plain numbers for checkpoints."""
        return dict(self.__dict__)


@dataclass
class EvalResult:
    """One evaluation: per-episode outcomes of the fixed evaluation set."""

    success: NDArray[np.bool_]
    reward: NDArray[np.float64]
    nav_steps: NDArray[np.int64]
    dialog_turns: NDArray[np.int64]
    dialogs: NDArray[np.int64]

    @classmethod
    def zeros(cls, n: int) -> EvalResult:
        """An empty result for ``n`` episodes."""
        counts = [np.zeros(n, dtype=np.int64) for _ in range(3)]
        return cls(np.zeros(n, dtype=bool), np.zeros(n), *counts)

    @property
    def success_rate(self) -> float:
        """Fraction of successful episodes."""
        return float(self.success.mean())


class Trainer:
    """Holds a run's world, agents and counters; `run` trains to the frame budget."""

    def __init__(self, config: ExperimentConfig) -> None:
        set_torch_determinism()
        self.config = config
        spec = config.spec
        self.house: House = resolve_house(config.house, config.data_dir or None)
        self.targets: list[Target] = choose_targets(
            self.house,
            max_distance=config.task.max_start_distance,
            categories=list(config.task.targets) or None,
        )
        self.visual = feature_table(self.house, config.task.visual, config.task.perception)
        seeds = np.random.SeedSequence(config.seed).spawn(4)
        env_seed, central_seed, dialog_seed, _ = (int(s.generate_state(1)[0]) for s in seeds)
        self.envs = self._batched(config.n_envs, env_seed)
        obs_dim = self.envs.obs_dim
        if spec.central == "dqn":
            self.central: DQNAgent | A2CAgent = DQNAgent(
                obs_dim, spec.n_actions, config.dqn, central_seed
            )
        else:
            self.central = A2CAgent(obs_dim, spec.n_actions, config.a2c, central_seed)
        self.dialog_agent: DialogAgent | None = None
        if spec.dialog == "learned":
            n_dialog = len(robot_actions(self.house.vocabulary))
            dim = state_dim(len(self.house.vocabulary), config.operator.max_turns)
            dqn = DQNAgent(dim, n_dialog, config.dialog_dqn, dialog_seed)
            self.dialog_agent = LearnedDialogAgent(dqn, config.dialog_learning)
        elif spec.dialog == "rule":
            self.dialog_agent = RuleDialogAgent(config.rule_dialog)
        self.coordinator = self._coordinator(self.envs)
        self.frames = 0
        self.episodes = 0
        self.last_update_frames = 0
        self.window = Window()
        self.rollout = Rollout.empty()
        self.rows: list[dict[str, Any]] = []
        self.wall_seconds = 0.0
        self.eval_targets, self.eval_poses = self._evaluation_set()

    # -- construction -----------------------------------------------------------------------

    def _batched(self, n: int, seed: int) -> BatchedNavigation:
        return BatchedNavigation(
            self.house,
            self.targets,
            self.visual,
            n,
            noise=self.config.task.noise,
            rewards=self.config.rewards,
            max_steps=self.config.task.max_steps,
            seed=seed,
            perception=self.config.task.perception,
        )

    def _coordinator(self, envs: BatchedNavigation) -> Coordinator:
        spec = self.config.spec
        return Coordinator(
            envs,
            self.central,
            self.dialog_agent,
            central_dialog_action=spec.dialog == "learned",
            trigger=self.config.trigger if spec.dialog == "rule" else None,
            operator=self.config.operator,
            dialog_rewards=self.config.dialog_rewards,
        )

    def _evaluation_set(
        self, seed: int | None = None, n: int | None = None
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Fixed (target, start pose) pairs, drawn as training episodes are drawn."""
        rng = np.random.default_rng(self.config.eval_seed if seed is None else seed)
        n = self.config.eval_episodes if n is None else n
        targets = rng.integers(len(self.targets), size=n)
        poses = np.array(
            [
                self.targets[t].start_poses[rng.integers(self.targets[t].start_poses.size)]
                for t in targets
            ],
            dtype=np.int64,
        )
        return targets, poses

    # -- training ---------------------------------------------------------------------------

    @property
    def progress(self) -> float:
        """Fraction of the frame budget used."""
        return self.frames / self.config.frames

    def train_step(self) -> None:
        """One batched step of every robot (Algorithm 1, lines 6–13), then due updates."""
        envs, coord = self.envs, self.coordinator
        obs = envs.observations()
        decision = coord.decide(obs, explore=True, progress=self.progress)
        actions = decision.actions
        asked = actions == DIALOG
        learn_dialog = isinstance(self.dialog_agent, LearnedDialogAgent)
        if learn_dialog:
            self.dialog_agent.progress = self.progress  # its ε schedule follows the frames
        outcome = coord.talk(actions, explore=True, record=learn_dialog) if asked.any() else None
        success = outcome.success if outcome is not None else None
        rewards, terminated, truncated = envs.step(actions, success)
        next_obs = envs.observations()
        self._store(obs, decision, rewards, next_obs, terminated, truncated)
        if outcome is not None:
            self.window.dialogs += int(asked.sum())
            self.window.successful_dialogs += int(outcome.success[asked].sum())
            self.window.dialog_turns += int(outcome.turns[asked].sum())
        done = terminated | truncated
        finished = int(done.sum())
        self.window.episodes += finished
        self.window.successes += int(terminated.sum())
        envs.reset(done)
        coord.episodes_ended(done)
        self.frames += envs.n_envs
        self._learn(finished)

    def _store(
        self,
        obs: NDArray[np.float32],
        decision: StepDecision,
        rewards: NDArray[np.float64],
        next_obs: NDArray[np.float32],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
    ) -> None:
        """Central transitions: into B^C (DQN) or the current rollout (A2C)."""
        actions, stored = decision.actions, decision.stored
        if isinstance(self.central, DQNAgent):
            keep = stored & (actions < self.central.n_actions)
            self.central.buffer.add(
                obs[keep], actions[keep], rewards[keep], next_obs[keep], terminated[keep]
            )
            return
        r = self.rollout
        r.obs.append(obs)
        r.actions.append(np.minimum(actions, self.central.n_actions - 1))
        r.rewards.append(rewards)
        r.terminated.append(terminated)
        r.truncated.append(truncated)
        r.final_obs.append(next_obs)  # before the reset: what truncated episodes bootstrap from
        r.mask.append(stored & (actions < self.central.n_actions))
        r.chosen.append(~decision.commanded)

    def _learn(self, finished: int) -> None:
        """A2C every n_steps; DQNs every `update_every_episodes` navigation episodes."""
        if isinstance(self.central, A2CAgent) and len(self.rollout) >= self.central.config.n_steps:
            self.central.update(self.rollout, self.envs.observations())
            self.rollout = Rollout.empty()
        before = self.episodes
        self.episodes += finished
        period = (
            self.config.dqn.update_every_episodes
            if isinstance(self.central, DQNAgent)
            else self.config.dialog_dqn.update_every_episodes
        )
        rounds = self.episodes // period - before // period
        for _ in range(rounds):
            if isinstance(self.central, DQNAgent):
                self.central.update(frames=self.frames - self.last_update_frames)
            if isinstance(self.dialog_agent, LearnedDialogAgent):
                self.dialog_agent.update()
            self.last_update_frames = self.frames
        if isinstance(self.central, DQNAgent):
            target = self.config.dqn.target_every_episodes
            if self.episodes // target > before // target:
                self.central.sync_target()

    # -- evaluation -------------------------------------------------------------------------

    def evaluate(self, n_episodes: int | None = None) -> EvalResult:
        """Greedy policies, noise on, the fixed evaluation set, all episodes stepped together."""
        targets, poses = self.eval_targets, self.eval_poses
        if n_episodes is not None and n_episodes != len(targets):
            targets, poses = self._evaluation_set(self.config.eval_seed + 1, n_episodes)
        envs = self._batched(len(targets), self.config.eval_seed)
        envs.set_episodes(targets, poses)
        coord = self._coordinator(envs)
        n = len(targets)
        done = np.zeros(n, dtype=bool)
        result = EvalResult.zeros(n)
        for _ in range(self.config.task.max_steps):
            decision = coord.decide(envs.observations(), explore=False, progress=self.progress)
            actions = np.where(done, 0, decision.actions)
            asked = actions == DIALOG
            outcome = coord.talk(actions, explore=False, record=False) if asked.any() else None
            rewards, terminated, truncated = envs.step(
                actions, outcome.success if outcome else None
            )
            live = ~done
            result.reward += np.where(live, rewards, 0.0)
            result.nav_steps += live & (actions < N_MOVES)
            if outcome is not None:
                result.dialog_turns += np.where(live, outcome.turns, 0)
                result.dialogs += live & asked
            result.success |= live & terminated
            done |= terminated | truncated
            if done.all():
                break
        return result

    def record_evaluation(self) -> dict[str, Any]:
        """Evaluate and append one metrics row."""
        ev = self.evaluate()
        w = self.window
        row = {
            "frames": self.frames,
            "success_rate": round(ev.success_rate, 6),
            "mean_reward": round(float(ev.reward.mean()), 6),
            "mean_cost": round(float(total_cost(ev.nav_steps, ev.dialog_turns).mean()), 6),
            "successful_dialogs_in_window": w.successful_dialogs,
            "dialogs_in_window": w.dialogs,
            "mean_dialog_turns": round(w.dialog_turns / w.dialogs, 6) if w.dialogs else 0.0,
            "episodes_in_window": w.episodes,
            "dialogs_per_episode": round(w.dialogs / w.episodes, 6) if w.episodes else 0.0,
            "train_success_rate": round(w.successes / w.episodes, 6) if w.episodes else 0.0,
            "eval_dialogs_per_episode": round(float(ev.dialogs.mean()), 6),
            "wall_seconds": round(self.wall_seconds, 3),
        }
        self.rows.append(row)
        self.window = Window()
        return row

    # -- checkpoints ------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue the run exactly."""
        envs = self.envs
        dialog = (
            self.dialog_agent.state_dict()
            if isinstance(self.dialog_agent, LearnedDialogAgent)
            else None
        )
        r = self.rollout
        return {
            "config": to_dict(self.config),
            "frames": self.frames,
            "episodes": self.episodes,
            "last_update_frames": self.last_update_frames,
            "window": self.window.as_dict(),
            "rows": self.rows,
            "wall_seconds": self.wall_seconds,
            "envs": {
                "poses": torch.from_numpy(envs.poses.copy()),
                "target_index": torch.from_numpy(envs.target_index.copy()),
                "steps": torch.from_numpy(envs.steps.copy()),
                "nav_steps": torch.from_numpy(envs.nav_steps.copy()),
                "rng": envs.rng.bit_generator.state,
            },
            "coordinator": _tensors(self.coordinator.state_dict()),
            "central": self.central.state_dict(),
            "dialog": dialog,
            "rollout": {
                k: [torch.from_numpy(np.asarray(x)) for x in getattr(r, k)]
                for k in r.__dataclass_fields__
            },
            "torch_rng": torch.get_rng_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from `state_dict`."""
        self.frames = int(state["frames"])
        self.episodes = int(state["episodes"])
        self.last_update_frames = int(state["last_update_frames"])
        self.window = Window(**state["window"])
        self.rows = [dict(row) for row in state["rows"]]
        self.wall_seconds = float(state["wall_seconds"])
        e = state["envs"]
        self.envs.poses[:] = e["poses"].numpy()
        self.envs.target_index[:] = e["target_index"].numpy()
        self.envs.steps[:] = e["steps"].numpy()
        self.envs.nav_steps[:] = e["nav_steps"].numpy()
        self.envs.rng.bit_generator.state = e["rng"]
        self.coordinator.load_state_dict(_arrays(state["coordinator"]))
        self.central.load_state_dict(state["central"])
        if isinstance(self.dialog_agent, LearnedDialogAgent):
            self.dialog_agent.load_state_dict(state["dialog"])
        saved = {k: [x.numpy() for x in v] for k, v in state["rollout"].items()}
        # checkpoints of version 0.1.0 before `chosen` existed: every step was the policy's
        saved.setdefault("chosen", [np.ones_like(m) for m in saved["mask"]])
        self.rollout = Rollout(**saved)
        torch.set_rng_state(state["torch_rng"])


def _tensors(state: Any) -> Any:
    if isinstance(state, dict):
        return {k: _tensors(v) for k, v in state.items()}
    if isinstance(state, np.ndarray):
        return torch.from_numpy(state.copy())
    return state


def _arrays(state: Any) -> Any:
    if isinstance(state, dict):
        return {k: _arrays(v) for k, v in state.items()}
    if isinstance(state, torch.Tensor):
        return state.numpy()
    return state


# -- runs -----------------------------------------------------------------------------------

ProgressCallback = Callable[[int, dict[str, Any] | None], None]


def prepare_run_dir(config: ExperimentConfig, out: Path) -> None:
    """Create the run directory with its config, or check that an existing one matches."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / CONFIG_FILE
    if path.exists():
        import tomllib

        saved = saved_config(tomllib.loads(path.read_text(encoding="utf-8")))
        # where the data lives is not part of the experiment: a resume may point elsewhere
        if replace(saved, data_dir="") != replace(config, data_dir=""):
            raise ConfigError(
                f"{out} holds a run with a different config; use another --out or delete it"
            )
        return
    atomic_write_text(path, dumps_toml(config))


def train(
    config: ExperimentConfig,
    out: str | Path,
    *,
    progress: ProgressCallback | None = None,
    stop_after_evals: int | None = None,
    tensorboard: bool = True,
) -> Path:
    """Train (or resume) a run into ``out``; return the run directory.

    Args:
        config: the run's configuration.
        out: run directory; an existing checkpoint there is resumed.
        progress: called as ``progress(frames, row_or_None)`` after every step.
        stop_after_evals: stop after this many new evaluations (tests of resume).
        tensorboard: also log the rows to ``out/tensorboard`` when tensorboard is installed.
    """
    out = Path(out)
    prepare_run_dir(config, out)
    if (out / DONE_FILE).exists():
        return out
    trainer = Trainer(config)
    checkpoint = out / CHECKPOINT_FILE
    board = TensorBoardLog(out, enabled=tensorboard)
    try:
        if checkpoint.exists():
            trainer.load_state_dict(load_torch(checkpoint))
            log.info("resumed %s at %d frames", out, trainer.frames)
        else:
            board.row(_evaluate_and_save(trainer, out))
        if not _train_loop(trainer, out, board, progress, stop_after_evals):
            return out
    finally:
        board.close()
    atomic_write_text(out / DONE_FILE, f"{trainer.frames}\n")
    return out


def _train_loop(
    trainer: Trainer,
    out: Path,
    board: TensorBoardLog,
    progress: ProgressCallback | None,
    stop_after_evals: int | None,
) -> bool:
    """Train to the frame budget, evaluating and checkpointing; False if stopped early."""
    config = trainer.config
    started = time.perf_counter() - trainer.wall_seconds
    evals = 0
    while trainer.frames < config.frames:
        trainer.train_step()
        trainer.wall_seconds = time.perf_counter() - started
        row = None
        if trainer.frames % config.eval_every == 0 or trainer.frames >= config.frames:
            row = _evaluate_and_save(trainer, out)
            board.row(row)
            evals += 1
        if progress is not None:
            progress(trainer.frames, row)
        if stop_after_evals is not None and evals >= stop_after_evals:
            return False
    return True


def _evaluate_and_save(trainer: Trainer, out: Path) -> dict[str, Any]:
    row = trainer.record_evaluation()
    save_torch(out / CHECKPOINT_FILE, trainer.state_dict())
    write_csv(out / METRICS_FILE, METRIC_COLUMNS, trainer.rows)
    return row


def load_run(run_dir: str | Path) -> Trainer:
    """A trainer restored from a run directory's config and checkpoint."""
    run_dir = Path(run_dir)
    try:
        import tomllib

        data = tomllib.loads((run_dir / CONFIG_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{run_dir}: not a run directory (no {CONFIG_FILE})") from None
    config = saved_config(data)
    trainer = Trainer(config)
    if not (run_dir / CHECKPOINT_FILE).exists():
        raise ConfigError(f"{run_dir}: no checkpoint yet")
    trainer.load_state_dict(load_torch(run_dir / CHECKPOINT_FILE))
    return trainer


def read_metrics(run_dir: str | Path) -> list[dict[str, str]]:
    """The rows of a run's metrics.csv."""
    path = Path(run_dir) / METRICS_FILE
    if not path.exists():
        raise ConfigError(f"{run_dir}: no {METRICS_FILE}")
    return read_csv(path)
