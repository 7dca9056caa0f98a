"""The published policies by name: an index of every ``policy.pt`` under ``docs/results``.

A results tree commits each run's final policy beside its evidence,
``docs/results/<tree>/runs/<condition>/<method>__<house>__<seed>/policy.pt``
(`gvdn.reporting.evidence`). The index is computed from those files each time it is asked for,
never written down, so it stays true when policies are republished, added or removed.

A policy's *name* is its path under ``docs/results`` without the ``runs/`` folder and
``policy.pt``: ``<tree>/<condition>/<method>__<house>__<seed>``, e.g.
``policies/line-of-sight_scene/gvdn-d__house-I__0`` (the paper's own tree, ``docs/results``
itself, has no ``<tree>/`` part: ``line-of-sight_scene_tcbot-dialog/gvdn-a__house-I__0``). A
house list joined by commas is shortened to its first house and the count of the others
(``HxpKQynjfin+7``: 8 scan ids make a 120-character name), unless two policies would then
share a name, when both keep the whole list. A name changes only when its files move.

`gvdn policies` lists them; `gvdn evaluate NAME`, `gvdn operator --robot NAME` and
`gvdn.load_policy(NAME)` take a name wherever they take a run directory (`resolve_run`).
This module reads text files only (no torch), so listing costs nothing to import.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from gvdn.errors import ConfigError

POLICY_FILE = "policy.pt"
RUNS_FOLDER = "runs"
RESULTS_ENV = "GVDN_RESULTS_DIR"
"""where the results trees are, when not the clone's ``docs/results`` (tests, another checkout)"""


def results_root() -> Path:
    """The folder whose trees hold the published policies: ``$GVDN_RESULTS_DIR`` or the
    ``docs/results`` of the clone this package runs from."""
    given = os.environ.get(RESULTS_ENV)
    return Path(given) if given else Path(__file__).resolve().parents[2] / "docs" / "results"


@dataclass(frozen=True)
class PublishedPolicy:
    """One published policy: its name, its run directory and what its files say of it."""

    name: str
    run_dir: Path
    method: str
    condition: str
    """the run's condition folder (perception, features, variant), ``""`` in a one-condition tree"""
    trained_on: str
    """the ``house`` of its config.toml: a house, a set name or houses joined by commas"""
    seed: int
    frames: int
    """the frames of its last metrics row (the policy's)"""
    figure: float
    """its published success rate: on the unseen houses (``unseen.json``) when it has one,
    else its last evaluation's (the last metrics.csv row)"""
    figure_source: str
    """``unseen.json`` or ``metrics.csv``"""
    size: int
    """bytes of policy.pt"""


def policy_names(root: Path | None = None) -> dict[str, Path]:
    """Every published policy's name → its run directory, sorted by name (from the paths
    alone: what resolving a name costs)."""
    root = results_root() if root is None else Path(root)
    if not root.is_dir():
        return {}
    found = sorted(p.parent for p in root.rglob(POLICY_FILE) if p.is_file())
    parts = [_parts(d.relative_to(root)) for d in found]
    short = ["/".join([*head, _short_run(run)]) for head, run in parts]
    names = ["/".join([*head, run]) if short.count(s) > 1 else s for s, (head, run) in zip(short, parts, strict=True)]
    return dict(sorted(zip(names, found, strict=True)))


def published_policies(root: Path | None = None) -> list[PublishedPolicy]:
    """Every ``policy.pt`` under ``root`` (default `results_root`) with what its files say,
    sorted by name."""
    return [_describe(name, d) for name, d in policy_names(root).items()]


def resolve_run(spec: str | Path, root: Path | None = None) -> Path:
    """A run directory given as a path or as a published policy's name (a path that exists
    wins). Anything else is a one-line error that says where the names are listed."""
    path = Path(spec)
    if path.exists():
        return path
    by_name = policy_names(root)
    if str(spec) in by_name:
        return by_name[str(spec)]
    raise ConfigError(f"{spec}: not a run directory, nor the name of a published policy "
                      "(`gvdn policies` lists them)")  # fmt: skip


def _parts(relative: Path) -> tuple[list[str], str]:
    """(name parts before the run, the run directory's name) of a run path under the root:
    ``cross-house/runs/<condition>/<run>`` → (``["cross-house", "<condition>"]``, ``<run>``)."""
    names = list(relative.parts)
    head = [n for n in names[:-1] if n != RUNS_FOLDER]
    return head, names[-1]


def _short_run(run: str) -> str:
    """``<method>__<house>__<seed>`` with a comma-joined house list as ``first+N``."""
    pieces = run.split("__")
    if len(pieces) == 3 and "," in pieces[1]:
        houses = pieces[1].split(",")
        pieces[1] = f"{houses[0]}+{len(houses) - 1}"
    return "__".join(pieces)


def _describe(name: str, run_dir: Path) -> PublishedPolicy:
    config = _toml(run_dir / "config.toml")
    pieces = run_dir.name.split("__")
    method = str(config.get("method", pieces[0]))
    seed = int(config.get("seed", pieces[-1] if pieces[-1].isdigit() else 0))
    frames, figure, source = _last_row(run_dir / "metrics.csv")
    unseen = run_dir / "unseen.json"
    if unseen.is_file():
        try:
            figure, source = float(json.loads(unseen.read_text(encoding="utf-8"))["success_rate"]), "unseen.json"
        except (ValueError, KeyError, TypeError):
            pass
    condition = run_dir.parent.name if run_dir.parent.parent.name == RUNS_FOLDER else ""
    return PublishedPolicy(name, run_dir, method, condition, str(config.get("house", pieces[1] if len(pieces) == 3 else "?")),
                           seed, frames, figure, source, (run_dir / POLICY_FILE).stat().st_size)  # fmt: skip


def _toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return {}


def _last_row(path: Path) -> tuple[int, float, str]:
    """(frames, success rate, ``metrics.csv``) of a metrics file's last row (0, NaN without one)."""
    try:
        rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
        return int(rows[-1]["frames"]), float(rows[-1]["success_rate"]), "metrics.csv"
    except (OSError, IndexError, KeyError, ValueError):
        return 0, float("nan"), "metrics.csv"
