"""R2R's trajectory file: what an external scorer of the field reads.

Room-to-Room's evaluation (peteanderson80/Matterport3DSimulator, ``tasks/R2R/eval.py``,
``Evaluation.score``) reads a JSON list with one entry per episode,
``{"instr_id": str, "trajectory": [[viewpoint_id, heading_rads, elevation_rads], ...]}``,
the start included, and scores the viewpoints (navigation error from the last, oracle error
from the nearest, path length between consecutive ones). `gvdn evaluate --trajectories FILE`
writes that layout beside its own JSON: one entry per episode of its ``episodes`` list, in
order, ``instr_id`` the episode's index in that list (and in the episode file it plays, with
``--episodes FILE``), one triple per viewpoint visited, with the heading and elevation the
robot arrived with, in radians as MatterSim gives them (`gvdn.world.navigation.heading_rad`).
Our episodes have no R2R path ids, so R2R's own scorer, which looks episodes up by its path
ids, cannot score them as they are; a scorer that joins on ``instr_id`` can.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gvdn.errors import ConfigError
from gvdn.experiments.storage import atomic_write_text
from gvdn.world.navigation import elevation_rad, heading_rad


def r2r_trajectories(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """R2R's entries of episode records (each with ``path`` and ``path_views``)."""
    out = []
    for i, r in enumerate(records):
        path, views = r["path"], r["path_views"]
        if len(path) != len(views):
            raise ConfigError(f"episode {i}: {len(path)} viewpoints but {len(views)} views")
        out.append({"instr_id": str(i),
                    "trajectory": [[v, heading_rad(int(h)), elevation_rad(int(e))]
                                   for v, (h, e) in zip(path, views, strict=True)]})  # fmt: skip
    return out


def write_trajectories(records: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write R2R's trajectory file of ``records`` (a one-line error if it cannot be written)."""
    target = Path(path)
    try:
        atomic_write_text(target, json.dumps(r2r_trajectories(records), indent=1) + "\n")
    except OSError as exc:
        raise ConfigError(f"--trajectories {target}: cannot write it ({exc.strerror})") from None
    return target
