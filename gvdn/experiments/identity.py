"""What makes a checkpoint or a policy one run's and no other's, and the check on loading it.

A checkpoint stores its run's whole config; a policy (``policy.pt``) stores its `identity_of`.
`check_identity` compares them with the run directory's config.toml (issue 30): a file copied
into another run's directory, or a config.toml edited under a checkpoint, is refused with
every differing field named, instead of silently evaluating or resuming another run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gvdn.errors import CheckpointError, GvdnError
from gvdn.experiments.config import ExperimentConfig, migrate, saved_config, to_dict

IDENTITY_FIELDS = ("method", "house", "seed", "task.visual", "task.perception")
"""what makes a checkpoint or policy one run's and no other's: the method, the house set,
the seed, the features and the perception (``gvdn evaluate --house`` evaluates on other
houses on purpose: it reads the run's own config first)"""


def identity_of(config: ExperimentConfig) -> dict[str, Any]:
    """The `IDENTITY_FIELDS` of a config, as plain values."""
    return {"method": config.method, "house": config.house, "seed": config.seed,
            "task.visual": config.task.visual,
            "task.perception": to_dict(config.task.perception)}  # fmt: skip


def identity_of_dict(data: dict[str, Any]) -> dict[str, Any] | None:
    """`identity_of` a config stored in a checkpoint (None if it does not read as one)."""
    try:
        return identity_of(saved_config(migrate(dict(data))))
    except (GvdnError, TypeError, ValueError, KeyError):
        return None


def check_identity(path: Path, stored: dict[str, Any] | None, config: ExperimentConfig) -> None:
    """Refuse a checkpoint or policy at ``path`` recording another run than ``config``,
    naming every field that differs (nothing to compare: nothing refused)."""
    if stored is None:
        return
    run = identity_of(config)
    differ = [f"{k} {_short(stored.get(k))} (config.toml: {_short(run[k])})"
              for k in IDENTITY_FIELDS if k in stored and stored[k] != run[k]]  # fmt: skip
    if differ:
        raise CheckpointError(
            f"{path}: it is not this run's: it records {'; '.join(differ)}; "
            "train or evaluate it from its own run directory"
        )


def _short(value: Any) -> str:
    """A field's value in a message: a perception by its differing parts, else as is."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}={v}" for k, v in value.items()) + "}"
    return repr(value) if isinstance(value, str) else str(value)
