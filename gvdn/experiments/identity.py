"""What makes a checkpoint or a policy one run's and no other's, and the check against a run.

A checkpoint stores its run's config and a policy its `identity_of`; loading either
(`gvdn.experiments.runner`, `gvdn.experiments.policies`) compares them with the run directory's
config.toml and refuses a mismatch, naming every differing field. A resume (`check_resume`)
compares every field but ``data_dir``: any other changes what training does or what its rows
mean, so a checkpoint of another config never continues silently under this one's name.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gvdn.errors import CheckpointError, GvdnError
from gvdn.experiments.config import ExperimentConfig, flat, migrate, saved_config, to_dict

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


RESUME_MAY_DIFFER = ("data_dir", "frames")
"""fields a resume may change: where the data lives, and the budget (a larger ``--frames``
continues a finished run, docs/agents.md; the runner refuses one below the frames trained)"""


def check_resume(path: Path, stored: dict[str, Any], config: ExperimentConfig) -> None:
    """Refuse to resume from a checkpoint at ``path`` whose recorded config (``stored``) differs
    from the run's ``config`` in any field but `RESUME_MAY_DIFFER`, naming each (a recorded config that
    does not read as one, from a layout older than `migrate` knows: the identity check only)."""
    try:
        recorded = flat(to_dict(saved_config(migrate(dict(stored)))))
    except (GvdnError, TypeError, ValueError, KeyError):
        check_identity(path, identity_of_dict(stored), config)
        return
    run = flat(to_dict(config))
    differ = [f"{k} {_short(recorded.get(k))} (config.toml: {_short(run.get(k))})"
              for k in sorted(set(recorded) | set(run))
              if k not in RESUME_MAY_DIFFER and recorded.get(k) != run.get(k)]  # fmt: skip
    if differ:
        raise CheckpointError(
            f"{path}: it is not this run's: it records {'; '.join(differ)}; resuming it would "
            "train another config under this one's name: train it from its own run directory"
        )


def _short(value: Any) -> str:
    """A field's value in a message: a perception by its differing parts, else as is."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}={v}" for k, v in value.items()) + "}"
    return repr(value) if isinstance(value, str) else str(value)
