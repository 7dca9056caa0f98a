"""Published policies: a run's final networks alone, small enough to commit beside its metrics.

A checkpoint holds everything needed to continue training (replay buffers, optimizer state, the
robots' episodes); a *policy* holds only the networks that act: the central agent's
(``q`` of a DQN, ``actor`` and ``critic`` of an A2C) and the dialog DQN's ``q``, at the run's
final frame. ``policy.pt`` is written beside ``done`` at the end of every run and copied into
a results tree with the other evidence, so `gvdn evaluate`, `gvdn demo --run` and
`gvdn operator --robot` run a published policy on a fresh clone without training
(`gvdn.experiments.runner.load_run` reads either file). It is a torch file of tensors and
numbers only, with its sha256, checked on load like a checkpoint
(`gvdn.experiments.storage.load_torch`).

A policy evaluates exactly as its run did at its last evaluation: acting reads the same
weights through the same forward pass, and the evaluation episodes and their noise come from
the run's config. A run trained as part of a seed group was evaluated in that group, whose
stacked forward pass may round differently from one seed's: evaluate such policies in their
group (`load_policies`) to get the metrics.csv's numbers to the last digit.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gvdn.errors import CheckpointError, ConfigError

POLICY_FILE = "policy.pt"
POLICY_FORMAT = "gvdn-policy"
NETWORKS = ("q", "actor", "critic")
"""the entries of an agent's per-seed state that are acting networks (`StackedMLP` rows, each
the attribute of the same name on the agent)"""


def policy_of(seed_state: dict[str, Any]) -> dict[str, Any]:
    """A policy from one seed's checkpoint state (`GroupTrainer.seed_states`): its frames and,
    per agent, its networks (no buffers, optimizers or generators)."""
    from gvdn.experiments.identity import identity_of_dict

    agents = [{k: v for k, v in agent.items() if k in NETWORKS} for agent in seed_state["agents"]]
    policy = {"format": POLICY_FORMAT, "version": 1, "frames": int(seed_state["frames"]),
              "agents": agents}  # fmt: skip
    identity = identity_of_dict(seed_state.get("config") or {})
    if identity is not None:  # the run it is (checked on load against the run's config.toml)
        policy["identity"] = identity
    return policy


def write_policy(run_dir: Path, seed_state: dict[str, Any]) -> Path:
    """Write ``policy.pt`` of one seed's state into its run directory (atomically)."""
    from gvdn.experiments.storage import save_torch

    path = Path(run_dir) / POLICY_FILE
    save_torch(path, policy_of(seed_state))
    return path


def read_policy(path: Path) -> dict[str, Any]:
    """A ``policy.pt`` (digest and values checked); a file that is not one is a one-line error."""
    from gvdn.experiments.storage import load_torch

    policy = load_torch(path)
    if not isinstance(policy, dict) or policy.get("format") != POLICY_FORMAT:
        raise CheckpointError(f"{path}: not a gvdn policy file")
    return policy


def load_policies(trainer: Any, policies: Sequence[dict[str, Any]], dirs: Sequence[Path]) -> None:
    """Put one policy per seed of ``trainer`` into its agents and set its frames (the policies
    must come from runs of the trainer's config, at one frame)."""
    frames = {int(p["frames"]) for p in policies}
    if len(frames) != 1:
        raise ConfigError(f"the policies of a group must be at one frame, got {sorted(frames)}")
    try:
        for i, policy in enumerate(policies):
            if len(policy["agents"]) != len(trainer.agents):
                raise ValueError(f"{len(policy['agents'])} agents, the run has {len(trainer.agents)}")
            for agent, networks in zip(trainer.agents, policy["agents"], strict=True):
                for name, weights in networks.items():
                    getattr(agent, name).load_seed_state(i, weights)
                if "q" in networks and hasattr(agent, "target"):
                    agent.target.load_seed_state(i, networks["q"])  # nothing learns from it here
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError, AttributeError) as exc:
        files = ", ".join(str(Path(d) / POLICY_FILE) for d in dirs)
        raise CheckpointError(f"{files}: the policy does not fit the run's config ({exc})") from None
    trainer.frames = frames.pop()


def export(run_dir: Path) -> Path:
    """Write a finished run's ``policy.pt`` from its checkpoint (for runs trained before runs
    wrote their policies)."""
    from gvdn.experiments.layout import CHECKPOINT_FILE
    from gvdn.experiments.storage import load_torch

    state = load_torch(Path(run_dir) / CHECKPOINT_FILE)
    return write_policy(Path(run_dir), state)


if __name__ == "__main__":  # python -m gvdn.experiments.policies RUN_DIR...: export policies
    import sys

    for name in sys.argv[1:]:
        print(export(Path(name)))
