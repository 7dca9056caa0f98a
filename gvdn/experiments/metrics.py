"""Metrics of a run, each defined once (paper §3.3 and A.2)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.world.geodesic import geodesic_m
from gvdn.world.house import N_VIEWS

METRIC_COLUMNS: tuple[str, ...] = (
    "frames",
    "success_rate",
    "mean_reward",
    "mean_cost",
    "successful_dialogs_in_window",
    "dialogs_in_window",
    "misled_dialogs_in_window",
    "mean_dialog_turns",
    "episodes_in_window",
    "dialogs_per_episode",
    "train_success_rate",
    "eval_dialogs_per_episode",
    "first_dialogs_in_window",
    "successful_first_dialogs_in_window",
    "spl",
    "navigation_error_m",
    "oracle_success",
    "td_loss",
    "mean_q",
    "policy_loss",
    "value_loss",
    "entropy",
    "dialog_td_loss",
    "dialog_mean_q",
    "wall_seconds",
)
"""columns of metrics.csv; every column but wall_seconds is a deterministic function of the seed.
``first_dialogs_in_window`` counts the dialogs a robot started at a viewpoint where it had not
asked before in its episode (the RBD trigger's rule), so that a dialog policy's success can be
told apart from a central policy that asks again and again where dialogs fail.
The learning columns (``td_loss`` … ``dialog_mean_q``) are means over the updates of the
evaluation window, empty where the method has no such learner or it did not update."""
LEARNING_COLUMNS: tuple[str, ...] = METRIC_COLUMNS[METRIC_COLUMNS.index("td_loss") : -1]
NAVIGATION_METRICS: tuple[str, ...] = (
    "spl", "navigation_error_m", "oracle_success", "path_length_m", "shortest_path_m")
"""the field's metrics of an episode (`navigation_metrics`); metrics.csv keeps the means of the
first three per evaluation (oracle_success as a rate)"""
NAV_STEP_COST = 2
"""a navigation step costs 2 units (A.2, "Total Cost")"""
DIALOG_TURN_COST = 1
"""a dialog turn costs 1 unit (A.2)"""


def total_cost(
    nav_steps: NDArray[np.integer], dialog_turns: NDArray[np.integer]
) -> NDArray[np.int64]:
    """Total cost per episode = 2 × locomotive steps + 1 × dialog turns (paper A.2)."""
    return NAV_STEP_COST * np.asarray(nav_steps) + DIALOG_TURN_COST * np.asarray(dialog_turns)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for z = 1.96)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def navigation_metrics(
    house: Any, target: Any, path: Sequence[int], success: bool
) -> dict[str, float | bool]:
    """The field's navigation metrics of one episode (docs/navigation.md §9), from the
    viewpoints it visited, in order, the start included.

    * ``shortest_path_m`` ℓ: metres along the viewpoint graph from the start viewpoint to the
      nearest viewpoint holding a target pose (noise-free, whatever the episode's noise did);
    * ``path_length_m`` p: metres moved, the graph distance between consecutive viewpoints
      summed (R2R's eval.py); a turn in place adds nothing;
    * ``spl``: S · ℓ / max(p, ℓ) (Anderson et al. 2018); when ℓ = 0 (the start viewpoint holds a
      target pose, only turns are needed) it is S;
    * ``navigation_error_m``: metres from the final viewpoint to the nearest target viewpoint;
    * ``oracle_success``: the path passed a target viewpoint.
    """
    distance = geodesic_m(house)
    goals = np.unique(np.asarray(target.poses) // N_VIEWS)
    visited = np.asarray(path, dtype=np.int64)
    shortest = float(distance[visited[0], goals].min())
    moved = float(distance[visited[:-1], visited[1:]].sum()) if len(visited) > 1 else 0.0
    spl = float(success) if shortest == 0.0 else float(success) * shortest / max(moved, shortest)
    return {
        "spl": spl,
        "navigation_error_m": float(distance[visited[-1], goals].min()),
        "oracle_success": bool(np.isin(visited, goals).any()),
        "path_length_m": moved,
        "shortest_path_m": shortest,
    }


def batch_navigation_metrics(
    house: Any, target: Any, paths: NDArray[np.int64], lengths: NDArray[np.int64],
    success: NDArray[np.bool_],
) -> dict[str, NDArray[Any]]:
    """`navigation_metrics` for many episodes of one house and target at once: ``paths`` holds
    each episode's visited viewpoints (this house's indices) in its first ``lengths`` columns."""
    distance = geodesic_m(house)
    goals = np.unique(np.asarray(target.poses) // N_VIEWS)
    n, width = paths.shape
    rows = np.arange(n)
    start, final = paths[:, 0], paths[rows, lengths - 1]
    shortest = distance[start][:, goals].min(axis=1)
    steps = np.arange(width - 1)[None, :] < (lengths - 1)[:, None]
    hops = distance[np.maximum(paths[:, :-1], 0), np.maximum(paths[:, 1:], 0)]
    moved = np.where(steps, hops, 0.0).sum(axis=1)
    visited = np.arange(width)[None, :] < lengths[:, None]
    on_goal = np.isin(np.maximum(paths, 0), goals) & visited
    s = success.astype(np.float64)
    spl = np.where(shortest == 0.0, s, s * shortest / np.maximum(np.maximum(moved, shortest), 1e-12))
    return {
        "spl": spl,
        "navigation_error_m": distance[final][:, goals].min(axis=1),
        "oracle_success": on_goal.any(axis=1),
        "path_length_m": moved,
        "shortest_path_m": shortest,
    }
