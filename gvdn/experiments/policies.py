"""Published policies: a run's final networks alone, small enough to commit beside its metrics.

A checkpoint holds everything needed to continue training (replay buffers, optimizer state, the
robots' episodes); a *policy* holds only the networks that act: the central agent's
(``q`` of a DQN, ``actor`` and ``critic`` of an A2C) and the dialog DQN's ``q``, at the run's
final frame. ``policy.pt`` is written beside ``done`` at the end of every run and copied into
a results tree with the other evidence, so `gvdn evaluate`, `gvdn demo --run` and
`gvdn operator --robot` run a published policy on a fresh clone without training
(`load_policy` reads either file). It is a torch file of tensors and numbers only, with its
sha256, checked on load like a checkpoint (`gvdn.experiments.storage.load_torch`).

`load_policy(run_dir)` is a trained run as a `Policy`: ``policy.act(obs)`` and what it was
trained on (method, houses, features, seed), its agents rebuilt from the run's config and
given the networks, with nothing of training (no trainer, replay buffers or optimizers).
`gvdn evaluate`, `gvdn demo`, the web page and the benchmark act through it (SB3's
``BaseAlgorithm.load`` + ``predict``, without the algorithm).

A policy evaluates exactly as its run did at its last evaluation: acting reads the same
weights through the same forward pass, and the evaluation episodes and their noise come from
the run's config. A run trained as part of a seed group was evaluated in that group, whose
stacked forward pass may round differently from one seed's: evaluate such policies in their
group (`load_policy_group`) to get the metrics.csv's numbers to the last digit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from gvdn.agents.base import Agent
from gvdn.agents.memory import MEMORY_DIM
from gvdn.agents.registry import build_central, build_learned_dialog
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.agents.torch_setup import set_torch_determinism
from gvdn.dialog.acts import robot_actions
from gvdn.dialog.session import OperatorFactory
from gvdn.dialog.state import state_dim
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.rules import World
from gvdn.errors import CheckpointError, ConfigError, first_line
from gvdn.experiments.config import MAX_FRAMES, ExperimentConfig, read_config, same_group
from gvdn.experiments.evaluation import (
    EvalResult,
    evaluate_on_houses,
    evaluate_seeds,
    evaluation_set,
)
from gvdn.experiments.houses import build_world
from gvdn.experiments.identity import check_identity, identity_of_dict
from gvdn.experiments.layout import CHECKPOINT_FILE, CONFIG_FILE
from gvdn.experiments.published import POLICY_FILE, resolve_run
from gvdn.experiments.storage import load_torch, save_torch
from gvdn.experiments.streams import seed_streams
from gvdn.world.house import House
from gvdn.world.episode_sets import SET_SPLITS, set_episodes
from gvdn.world.house_sets import expand_houses
from gvdn.world.task import Target

POLICY_FORMAT = "gvdn-policy"
NETWORKS = ("q", "actor", "critic")
"""the entries of an agent's per-seed state that are acting networks (`StackedMLP` rows, each
the attribute of the same name on the agent)"""


def policy_of(seed_state: dict[str, Any]) -> dict[str, Any]:
    """A policy from one seed's checkpoint state (`GroupTrainer.seed_states`): its frames and,
    per agent, its networks (no buffers, optimizers or generators)."""
    agents = [{k: v for k, v in agent.items() if k in NETWORKS} for agent in seed_state["agents"]]
    policy = {"format": POLICY_FORMAT, "version": 1, "frames": int(seed_state["frames"]),
              "agents": agents}  # fmt: skip
    identity = identity_of_dict(seed_state.get("config") or {})
    if identity is not None:  # the run it is (checked on load against the run's config.toml)
        policy["identity"] = identity
    return policy


def write_policy(run_dir: Path, seed_state: dict[str, Any]) -> Path:
    """Write ``policy.pt`` of one seed's state into its run directory (atomically)."""
    path = Path(run_dir) / POLICY_FILE
    save_torch(path, policy_of(seed_state))
    return path


def read_policy(path: Path) -> dict[str, Any]:
    """A ``policy.pt`` (digest and values checked); a file that is not one is a one-line error."""
    policy = load_torch(path)
    if not isinstance(policy, dict) or policy.get("format") != POLICY_FORMAT:
        raise CheckpointError(f"{path}: not a gvdn policy file")
    frames = policy.get("frames")
    if not (isinstance(frames, int) and not isinstance(frames, bool) and 0 <= frames <= MAX_FRAMES):
        shown = repr(frames) if len(repr(frames)) <= 40 else repr(frames)[:39] + "…"
        raise CheckpointError(f"{path}: a malformed policy file (frames must be a whole number "
                              f"0 … {MAX_FRAMES}, got {shown})")  # fmt: skip
    if not isinstance(policy.get("agents"), list) or not all(isinstance(a, dict) for a in policy["agents"]):
        raise CheckpointError(f"{path}: a malformed policy file (no list of agents' networks)")
    for k, networks in enumerate(policy["agents"]):
        for name, weights in networks.items():
            if not (isinstance(weights, torch.Tensor) and weights.dtype == torch.float32
                    and weights.dim() >= 1):  # fmt: skip
                got = f"{weights.dtype} of {weights.dim()} dimensions" if isinstance(
                    weights, torch.Tensor) else type(weights).__name__  # fmt: skip
                raise CheckpointError(f"{path}: a malformed policy file (agent {k}'s {name} must "
                                      f"be a float32 tensor, got {got})")  # fmt: skip
    return policy


@dataclass
class RunAgents:
    """A seed group's world and freshly built agents (rows seed-major): the trainer trains
    them, a `Policy` loads their networks."""

    world: World
    vocabulary: tuple[str, ...]
    """the dialog vocabulary: the union of the houses' (docs/design.md §9)"""
    obs_dim: int
    """the central agent's observation: visual feature ⊕ target word (⊕ dialog memory)"""
    central: Agent
    dialog_agent: Agent | None
    """the learned dialog DQN, the rule script, or None (a method without dialog)"""

    @property
    def houses(self) -> list[House]:
        return list(self.world.houses)

    @property
    def house(self) -> House:
        return self.world.houses[0]

    @property
    def targets(self) -> list[Target]:
        return [t for ts in self.world.targets for t in ts]

    @property
    def visual(self) -> NDArray[np.float32]:
        return self.world.visuals[0]


def build_agents(configs: Sequence[ExperimentConfig], world: World | None = None,
                 navigation_dim: int | None = None) -> RunAgents:  # fmt: skip
    """The world and the agents of a seed group's configs (each seed's agents from its own
    streams, `gvdn.experiments.streams.seed_streams`). A trainer that has built the world and
    its robots passes them (``navigation_dim``: their observation size), so that neither is
    built twice."""
    config = configs[0]
    spec = config.spec
    world = world or build_world(config, expand_houses(config.house))
    vocabulary = dialog_vocabulary(world.houses, config.operator.vocabulary)
    streams = [seed_streams(c.seed) for c in configs]
    if navigation_dim is None:
        navigation_dim = BatchedNavigation(world, None, None, 1, perception=config.task.perception).obs_dim
    obs_dim = navigation_dim + (MEMORY_DIM if spec.memory else 0)
    central = build_central(spec.central, config, obs_dim, spec.n_actions, [s[1] for s in streams])
    dialog: Agent | None = None
    if spec.dialog == "learned":
        dim = state_dim(len(vocabulary), config.operator.max_turns)
        dialog = build_learned_dialog(config.dialog_dqn, dim, len(robot_actions(vocabulary)), [s[2] for s in streams])
    elif spec.dialog == "rule":
        dialog = RuleDialogAgent(list(world.houses), len(configs), config.rule_dialog, vocabulary=vocabulary,
                                 perception=config.task.perception)  # fmt: skip
    return RunAgents(world, vocabulary, obs_dim, central, dialog)


class Policy:
    """The acting agents of one run, or of a group of runs that differ only in their seed
    (rows seed-major, as in training): the central agent, the dialog agent (the learned
    dialog DQN, the rule script, or None) and the world they were trained in."""

    def __init__(self, configs: Sequence[ExperimentConfig], networks: Sequence[dict[str, Any]],
                 files: Sequence[Path]) -> None:  # fmt: skip
        set_torch_determinism()
        self.configs = list(configs)
        self.config = config = self.configs[0]
        self.run_dirs = [Path(f).parent for f in files]
        self.n_seeds = len(self.configs)
        parts = build_agents(self.configs)
        self.world, self.vocabulary, self.obs_dim = parts.world, parts.vocabulary, parts.obs_dim
        self.houses, self.house, self.targets, self.visual = parts.houses, parts.house, parts.targets, parts.visual
        self.central, self.dialog_agent = parts.central, parts.dialog_agent
        self.agents = [a for a in (self.central, self.dialog_agent) if a is not None]
        self.frames = _load_networks(self.agents, networks, files)
        self.eval_episodes = evaluation_set(self.world, config.eval_seed, config.eval_episodes)

    # -- what it is ----------------------------------------------------------------------------

    @property
    def method(self) -> str:
        """The method it was trained by (``gvdn-a``, ``nav-rbd-a2c+memory`` …)."""
        return self.config.method

    @property
    def trained_on(self) -> str:
        """The houses it was trained on, as the config names them (a house, a set, a list)."""
        return self.config.house

    @property
    def features(self) -> str:
        """Its visual features (``scene:no-appearance`` …) and perception (``line-of-sight`` …)."""
        return f"{self.config.task.visual} ({self.config.task.perception.mode})"

    @property
    def seed(self) -> int:
        """The seed of its first run."""
        return self.config.seed

    @property
    def progress(self) -> float:
        """Its training progress (acting is greedy, so it changes nothing)."""
        return self.frames / self.config.frames

    # -- acting --------------------------------------------------------------------------------

    def act(self, obs: NDArray[np.float32], seed: int = 0) -> int:
        """The greedy central action of one observation (of `obs_dim`: a ``+memory`` method's
        observation holds the episode's `gvdn.agents.memory.DialogMemory`)."""
        row = np.asarray(obs, dtype=np.float32).reshape(1, -1)
        return int(self.central.act(row, np.array([seed], dtype=np.int64), False, self.progress)[0])

    def say(self, state: NDArray[np.float32], seed: int = 0, context: Any = None) -> int:
        """The greedy act of the learned dialog in one dialog state (`gvdn.dialog.state`)."""
        if self.dialog_agent is None:
            raise ConfigError(f"a {self.method} run has no dialog agent")
        row = np.asarray(state, dtype=np.float32).reshape(1, -1)
        return int(self.dialog_agent.act(row, np.array([seed], dtype=np.int64), False, self.progress, context)[0])

    # -- evaluating ----------------------------------------------------------------------------

    def evaluate(self, n_episodes: int | None = None, operator: OperatorFactory | None = None,
                 help_rule: str | None = None) -> EvalResult:  # fmt: skip
        """Greedy, noise on, the run's fixed evaluation set, as training evaluated it
        (`gvdn.experiments.evaluation.evaluate_seeds`). ``help_rule``: how its trigger and
        memory judge a dialog (default the config's; `trained_before_boundary` runs replay
        their metrics.csv with ``"oracle"``, the judgement they were trained and logged with)."""
        return evaluate_seeds(self.world, self.config, self.central, self.dialog_agent, self.eval_episodes,
                              n_seeds=self.n_seeds, progress=self.progress, vocabulary=self.vocabulary,
                              n_episodes=n_episodes, operator=operator, help_rule=help_rule)  # fmt: skip

    @property
    def trained_before_boundary(self) -> bool:
        """Its config predates the robot's own judgement of its dialogs (docs/design.md §17: no
        ``[trigger] help`` in its config.toml): its ask-again trigger and memory, if it has
        them, were trained and logged with the dialog's true success."""
        return any("help" not in _saved_trigger(d) for d in self.run_dirs)

    def evaluate_on(self, houses: str | Sequence[str], n_episodes: int | None = None,
                    episode_sets: Sequence[Any] | None = None) -> EvalResult:  # fmt: skip
        """On other houses (`gvdn.experiments.evaluation.evaluate_on_houses`): house names, scan
        ids or set names (``"r2r-val-unseen"``, alone or in a list). A named set that has
        committed episode files (``r2r-val-unseen``, ``r2r-test``) plays them, each episode with
        its own noise seed, unless ``n_episodes`` asks for drawn ones: the published figures."""
        names = [houses] if isinstance(houses, str) else list(houses)
        field = ",".join(names)
        if episode_sets is None and n_episodes is None and field in SET_SPLITS:
            episode_sets = set_episodes(field)
        houses = expand_houses(field)
        return evaluate_on_houses(self.config, self.central, self.dialog_agent, houses, n_seeds=self.n_seeds,
                                  progress=self.progress, vocabulary=self.vocabulary,
                                  feature_dim=self.visual.shape[1], n_episodes=n_episodes,
                                  episode_sets=episode_sets)  # fmt: skip


def load_policy(run_dir: str | Path) -> Policy:
    """A run directory's trained policy: from its checkpoint, or, without one, its published
    ``policy.pt`` (docstring above). ``run_dir`` may also be a published policy's name
    (``policies/line-of-sight_scene/gvdn-d__house-I__0``: `gvdn.experiments.published`)."""
    return load_policy_group([run_dir])


def load_policy_group(run_dirs: Sequence[str | Path]) -> Policy:
    """The runs of one seed group (configs equal but for the seed) as one `Policy`, each from
    its checkpoint, or each from its published policy when none has a checkpoint."""
    dirs = [resolve_run(d) for d in run_dirs]
    for d in dirs:
        if not (d / CONFIG_FILE).exists():
            raise ConfigError(f"{d}: not a run directory (no {CONFIG_FILE})")
    configs = [read_config(d / CONFIG_FILE) for d in dirs]
    same_group(configs)
    checkpoints = [d / CHECKPOINT_FILE for d in dirs]
    if all(p.exists() for p in checkpoints):
        networks = []
        for path, c in zip(checkpoints, configs, strict=True):
            state = load_torch(path)
            if isinstance(state.get("config"), dict):
                check_identity(path, identity_of_dict(state["config"]), c)
            networks.append(policy_of(state))
        return Policy(configs, networks, checkpoints)
    if not all((d / POLICY_FILE).exists() for d in dirs):
        missing = next(d for d, p in zip(dirs, checkpoints, strict=True) if not p.exists())
        raise ConfigError(f"{missing}: no checkpoint yet (and no published {POLICY_FILE})")
    policies = [read_policy(d / POLICY_FILE) for d in dirs]
    for d, c, policy in zip(dirs, configs, policies, strict=True):
        if isinstance(policy.get("identity"), dict):  # published before policies had one: none
            check_identity(d / POLICY_FILE, dict(policy["identity"]), c)
    return Policy(configs, policies, [d / POLICY_FILE for d in dirs])


def _load_networks(agents: Sequence[Agent], policies: Sequence[dict[str, Any]], files: Sequence[Path]) -> int:
    """Put one policy per seed (read from ``files``) into the agents; return their frame (the
    policies must come from runs of one config, at one frame)."""
    frames = {int(p["frames"]) for p in policies}
    if len(frames) != 1:
        raise ConfigError(f"the policies of a group must be at one frame, got {sorted(frames)}")
    try:
        for i, policy in enumerate(policies):
            if len(policy["agents"]) != len(agents):
                raise ValueError(f"{len(policy['agents'])} agents, the run has {len(agents)}")
            for agent, networks in zip(agents, policy["agents"], strict=True):
                for name, weights in networks.items():
                    getattr(agent, name).load_seed_state(i, weights)
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError, AttributeError) as exc:
        names = ", ".join(map(str, files))
        raise CheckpointError(f"{names}: the file does not fit the run's config ({first_line(exc)})") from None
    return frames.pop()


def export(run_dir: Path) -> Path:
    """Write a finished run's ``policy.pt`` from its checkpoint (for runs trained before runs
    wrote their policies)."""
    state = load_torch(Path(run_dir) / CHECKPOINT_FILE)
    return write_policy(Path(run_dir), state)


if __name__ == "__main__":  # python -m gvdn.experiments.policies RUN_DIR...: export policies
    import sys

    for name in sys.argv[1:]:
        print(export(Path(name)))


def _saved_trigger(run_dir: Path) -> dict[str, Any]:
    """The ``[trigger]`` table of a run's config.toml as written (no defaults filled in)."""
    import tomllib

    with (Path(run_dir) / CONFIG_FILE).open("rb") as f:
        return dict(tomllib.load(f).get("trigger", {}))
