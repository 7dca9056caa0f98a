"""Synthetic grids for the report's tests: run directories as `gvdn reproduce` writes them.

Curves are chosen to reproduce every claim of the paper (`paper_like`), to contradict every
one (`contrary`), or to leave GVDN-A within seed noise of the baselines (`noisy_tie`). A grid
can be given a condition (written into each run's config.toml) and dialogs.json files for the
methods that talk (`dialog_record`).
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gvdn.experiments.metrics import METRIC_COLUMNS
from gvdn.experiments.storage import write_csv

FRAMES = np.arange(0, 1_750_001, 25_000)
METHODS6 = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")
TALKING = ("nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")
LINE_OF_SIGHT = ("line-of-sight", "scene")
ANNOTATED = ("annotated", "semantic")
# final success and learning time constant (frames) per method, house-I; the "paper" condition
PAPER_CONDITION = {
    "nav-dqn": (0.35, 500_000),
    "nav-a2c": (0.30, 500_000),
    "nav-rbd-dqn": (0.45, 400_000),
    "nav-rbd-a2c": (0.50, 400_000),
    "gvdn-d": (0.70, 150_000),
    "gvdn-a": (0.80, 150_000),
}
ROOMS = ("lounge", "kitchen", "hallway")
"""each synthetic house's rooms; viewpoint v is in ROOMS[v % 3]"""
VIEWPOINTS = 6

Curve = Callable[[str, str, int, np.ndarray], dict[str, np.ndarray]]


def paper_like(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
    """Metrics that reproduce every claim: GVDN best and fastest, house-II harder, successful
    dialogs peaking around 400k then falling, GVDN cheapest."""
    final, tau = PAPER_CONDITION[method]
    if house == "house-II":
        final, tau = final * 0.7, tau * 1.5
    rng = np.random.default_rng(zlib.crc32(f"{method} {house} {seed}".encode()))
    success = np.clip(final * (1 - np.exp(-f / tau)) + rng.normal(0, 0.005, f.size), 0, 1)
    dialogs = 0.0 if method in ("nav-dqn", "nav-a2c") else 40.0
    successful = dialogs * (f / 400_000) * np.exp(1 - f / 400_000) + seed
    return _columns(
        f,
        success,
        successful,
        cost_scale=0.6 if method.startswith("gvdn") else 1.0,
        misled_share=0.4 * np.exp(-f / 300_000) + 0.05 * seed,
    )


def contrary(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
    """Metrics that contradict every claim: GVDN worst and slowest, house-II easier,
    successful dialogs rising to the end, GVDN most expensive."""
    final, tau = PAPER_CONDITION[method]
    if method.startswith("gvdn"):
        final, tau = 0.2, 900_000
    if house == "house-II":
        final, tau = min(1.0, final * 1.2), tau * 0.7
    rng = np.random.default_rng(zlib.crc32(f"{method} {house} {seed} contrary".encode()))
    success = np.clip(final * (1 - np.exp(-f / tau)) + rng.normal(0, 0.005, f.size), 0, 1)
    dialogs = 0.0 if method in ("nav-dqn", "nav-a2c") else 40.0
    successful = dialogs * f / f[-1] + seed
    return _columns(
        f,
        success,
        successful,
        cost_scale=1.5 if method.startswith("gvdn") else 1.0,
        misled_share=np.full(f.size, 0.3),
    )


def noisy_tie(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
    """GVDN-A a hair above the baselines with seed noise far larger than the gap."""
    final = {"gvdn-a": 0.52}.get(method, 0.50)
    spread = [-0.2, 0.0, 0.2][seed] if method == "gvdn-a" else [0.1, -0.1, 0.0][seed]
    success = np.full(f.size, np.clip(final + spread, 0, 1))
    return _columns(f, success, np.zeros(f.size), cost_scale=1.0, misled_share=np.zeros(f.size))


def _columns(
    f: np.ndarray,
    success: np.ndarray,
    successful: np.ndarray,
    cost_scale: float,
    misled_share: np.ndarray,
) -> dict[str, np.ndarray]:
    cost = cost_scale * (100 - 70 * success)
    dialogs = np.where(f > 0, np.round(2 * successful + 10 * (successful > 0)), 0)
    return {
        "frames": f,
        "success_rate": success,
        "mean_reward": 15 * success - 5,
        "mean_cost": cost,
        "successful_dialogs_in_window": np.where(f > 0, successful, 0),
        "dialogs_in_window": dialogs,
        "misled_dialogs_in_window": np.round(dialogs * np.clip(misled_share, 0, 1)),
        "mean_dialog_turns": np.full(f.size, 4.0),
        "episodes_in_window": np.full(f.size, 300),
        "dialogs_per_episode": np.where(f > 0, 3.0 * np.exp(-f / 200_000), 0),
        "train_success_rate": success,
        "eval_dialogs_per_episode": np.full(f.size, 0.5),
        "wall_seconds": f / 5000,
    }


def dialog_record(method: str, house: str, seed: int, perception: str) -> dict:
    """A dialogs.json: the script informs the room's own object; GVDN's learned policy informs
    ``sofa`` everywhere (wrong outside the lounge) unless the seed is odd in the kitchen."""
    own = {"lounge": "armchair", "kitchen": "stove", "hallway": "stair"}
    learned = method.startswith("gvdn")
    viewpoints = []
    for v in range(VIEWPOINTS):
        room = ROOMS[v % len(ROOMS)]
        script = {
            "acts": ["greeting", f"inform({own[room]})"],
            "success": True,
            "believed_room": room,
            "misled": False,
        }
        if not learned:
            policy = dict(script)
        elif room == "kitchen" and seed % 2:
            policy = {
                "acts": [f"inform({own[room]})", "inform(pot)"],
                "success": True,
                "believed_room": room,
                "misled": False,
            }
        else:
            wrong = room != "lounge"
            policy = {
                "acts": ["inform(sofa)"],
                "success": not wrong,
                "believed_room": "lounge",
                "misled": wrong,
            }
        viewpoints.append({"viewpoint": f"vp{v}", "room": room, "policy": policy, "script": script})
    return {
        "method": method,
        "seed": seed,
        "perception": perception,
        "houses": [{"house": house, "target": "stove", "viewpoints": viewpoints}],
    }


def config_text(method: str, house: str, seed: int, condition: tuple[str, str] | None) -> str:
    """A config.toml with the fields the report reads (no perception = a pre-§4a run)."""
    text = f'method = "{method}"\nhouse = "{house}"\nseed = {seed}\n'
    if condition is not None:
        mode, visual = condition
        text += f'\n[task]\nvisual = "{visual}"\n\n[task.perception]\nmode = "{mode}"\n'
    return text


def write_grid(
    root: Path,
    curve: Curve,
    methods: tuple[str, ...] = METHODS6,
    houses: tuple[str, ...] = ("house-I", "house-II"),
    seeds: tuple[int, ...] = (0, 1, 2),
    frames: np.ndarray = FRAMES,
    condition: tuple[str, str] | None = None,
    dialogs: bool = False,
) -> Path:
    """Write run directories like `gvdn reproduce` does: root/<method>__<house>__<seed>/ with
    metrics.csv, and with a ``condition`` a config.toml, with ``dialogs`` a dialogs.json."""
    for method in methods:
        for house in houses:
            for seed in seeds:
                run = root / f"{method}__{house}__{seed}"
                cols = curve(method, house, seed, frames)
                rows = [
                    {c: cols[c][i].item() if c in cols else "" for c in METRIC_COLUMNS}
                    for i in range(frames.size)
                ]
                write_csv(run / "metrics.csv", METRIC_COLUMNS, rows)
                if condition is not None:
                    (run / "config.toml").write_text(config_text(method, house, seed, condition))
                if dialogs and method in TALKING:
                    record = dialog_record(method, house, seed, (condition or ANNOTATED)[0])
                    (run / "dialogs.json").write_text(json.dumps(record, indent=1) + "\n")
    return root


def write_reproduce(root: Path, command: str, wall_seconds: float = 5400, runs: int = 36) -> None:
    """A reproduce.json with one invocation."""
    entry = {
        "command": command,
        "started": "2026-01-01T00:00:00+00:00",
        "wall_seconds": wall_seconds,
        "backend": "local",
        "workers": 2,
        "runs": {"trained": runs, "skipped": 0, "failed": 0},
    }
    (root / "reproduce.json").write_text(json.dumps({"invocations": [entry]}))
