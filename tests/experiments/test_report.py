"""RESULTS.md: statistics, and each claim marked correctly on synthetic grids built to
reproduce it, to contradict it, or to leave it within noise."""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from gvdn.experiments.metrics import METRIC_COLUMNS
from gvdn.experiments.report import (
    INCONCLUSIVE,
    NOT_REPRODUCED,
    REPRODUCED,
    Estimate,
    area_mean,
    check_claims,
    compare,
    load_runs,
    render_report,
    smooth,
    write_report,
)
from gvdn.experiments.storage import write_csv

SEED = 0
FRAMES = np.arange(0, 1_750_001, 25_000)
METHODS6 = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")
# final success and learning time constant (frames) per method, house-I; the "paper" world
PAPER_WORLD = {
    "nav-dqn": (0.35, 500_000), "nav-a2c": (0.30, 500_000), "nav-rbd-dqn": (0.45, 400_000),
    "nav-rbd-a2c": (0.50, 400_000), "gvdn-d": (0.70, 150_000), "gvdn-a": (0.80, 150_000),
}  # fmt: skip


Curve = Callable[[str, str, int, np.ndarray], dict[str, np.ndarray]]


def paper_like(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
    """Metrics that reproduce every claim: GVDN best and fastest, house-II harder, successful
    dialogs peaking around 400k then falling, GVDN cheapest."""
    final, tau = PAPER_WORLD[method]
    if house == "house-II":
        final, tau = final * 0.7, tau * 1.5
    rng = np.random.default_rng(zlib.crc32(f"{method} {house} {seed}".encode()))
    success = np.clip(final * (1 - np.exp(-f / tau)) + rng.normal(0, 0.005, f.size), 0, 1)
    dialogs = 0.0 if method in ("nav-dqn", "nav-a2c") else 40.0
    successful = dialogs * (f / 400_000) * np.exp(1 - f / 400_000) + seed
    return _columns(f, success, successful, cost_scale=0.6 if method.startswith("gvdn") else 1.0)


def contrary(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
    """Metrics that contradict every claim: GVDN worst and slowest, house-II easier,
    successful dialogs rising to the end, GVDN most expensive."""
    final, tau = PAPER_WORLD[method]
    if method.startswith("gvdn"):
        final, tau = 0.2, 900_000
    if house == "house-II":
        final, tau = min(1.0, final * 1.2), tau * 0.7
    rng = np.random.default_rng(zlib.crc32(f"{method} {house} {seed} contrary".encode()))
    success = np.clip(final * (1 - np.exp(-f / tau)) + rng.normal(0, 0.005, f.size), 0, 1)
    dialogs = 0.0 if method in ("nav-dqn", "nav-a2c") else 40.0
    successful = dialogs * f / f[-1] + seed
    return _columns(f, success, successful, cost_scale=1.5 if method.startswith("gvdn") else 1.0)


def noisy_tie(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
    """GVDN-A a hair above the baselines with seed noise far larger than the gap."""
    final = {"gvdn-a": 0.52}.get(method, 0.50)
    spread = [-0.2, 0.0, 0.2][seed] if method == "gvdn-a" else [0.1, -0.1, 0.0][seed]
    success = np.full(f.size, np.clip(final + spread, 0, 1))
    return _columns(f, success, np.zeros(f.size), cost_scale=1.0)


def _columns(f: np.ndarray, success: np.ndarray, successful: np.ndarray, cost_scale: float) -> dict[str, np.ndarray]:
    cost = cost_scale * (100 - 70 * success)
    return {
        "frames": f, "success_rate": success, "mean_reward": 15 * success - 5, "mean_cost": cost,
        "successful_dialogs_in_window": np.where(f > 0, successful, 0), "dialogs_in_window": 2 * successful,
        "mean_dialog_turns": np.full(f.size, 4.0), "episodes_in_window": np.full(f.size, 300),
        "dialogs_per_episode": np.where(f > 0, 3.0 * np.exp(-f / 200_000), 0),
        "train_success_rate": success, "eval_dialogs_per_episode": np.full(f.size, 0.5),
        "wall_seconds": f / 5000,
    }  # fmt: skip


def write_grid(root: Path, curve: Curve, methods: tuple[str, ...] = METHODS6,
               houses: tuple[str, ...] = ("house-I", "house-II"), seeds: tuple[int, ...] = (0, 1, 2),
               frames: np.ndarray = FRAMES) -> Path:  # fmt: skip
    """Write metrics.csv files like `gvdn reproduce` does: root/<method>__<house>__<seed>/."""
    for method in methods:
        for house in houses:
            for seed in seeds:
                cols = curve(method, house, seed, frames)
                rows = [{c: cols[c][i].item() if c in cols else "" for c in METRIC_COLUMNS}
                        for i in range(frames.size)]  # fmt: skip
                write_csv(root / f"{method}__{house}__{seed}" / "metrics.csv", METRIC_COLUMNS, rows)
    return root


def _verdicts(root: Path) -> dict[str, str]:
    return {c.key: c.verdict for c in check_claims(load_runs(root))}


# -- statistics ---------------------------------------------------------------------------


def test_estimate_t_interval_matches_hand_computation() -> None:
    e = Estimate((0.4, 0.5, 0.6))
    half = 4.303 * 0.1 / math.sqrt(3)
    assert e.mean == pytest.approx(0.5)
    assert e.interval == pytest.approx((0.5 - half, 0.5 + half))
    assert Estimate((0.3,)).interval is None
    assert Estimate((0.4, 0.5, 0.6)).format(percent=True) == "50 % [25, 75]"


def test_compare_follows_the_stated_rule() -> None:
    high, low = Estimate((0.8, 0.81, 0.79)), Estimate((0.5, 0.52, 0.48))
    assert compare("x", high, low).verdict == REPRODUCED
    assert compare("x", low, high).verdict == NOT_REPRODUCED
    assert compare("x", low, high, greater=False).verdict == REPRODUCED
    assert compare("x", Estimate((0.52, 0.9, 0.1)), low).verdict == INCONCLUSIVE
    assert compare("x", Estimate((0.6,)), Estimate((0.5,))).verdict == INCONCLUSIVE  # one seed
    assert compare("x", Estimate(()), low).verdict == INCONCLUSIVE


def test_auc_is_mean_success_over_training(tmp_path: Path) -> None:
    f = np.array([0, 1000, 2000])
    write_grid(tmp_path, lambda m, h, s, x: _columns(x, x / 2000, np.zeros(3), 1.0),
               methods=("gvdn-a",), houses=("house-I",), seeds=(0,), frames=f)  # fmt: skip
    [run] = load_runs(tmp_path)
    assert area_mean(run) == pytest.approx(0.5)
    assert smooth(np.array([1.0, 3.0, 5.0]), 2) == pytest.approx([1.0, 2.0, 4.0])


# -- claims ---------------------------------------------------------------------------------


def test_paper_like_grid_reproduces_every_claim(tmp_path: Path) -> None:
    verdicts = _verdicts(write_grid(tmp_path, paper_like))
    assert verdicts == dict.fromkeys("abcde", REPRODUCED)


def test_contrary_grid_reproduces_no_claim(tmp_path: Path) -> None:
    verdicts = _verdicts(write_grid(tmp_path, contrary))
    assert verdicts == dict.fromkeys("abcde", NOT_REPRODUCED)


def test_gap_within_seed_noise_is_inconclusive(tmp_path: Path) -> None:
    root = write_grid(tmp_path, noisy_tie, houses=("house-I",))
    [a] = [c for c in check_claims(load_runs(root)) if c.key == "a"]
    assert a.verdict == INCONCLUSIVE
    assert all(x.verdict == INCONCLUSIVE and "within noise" in x.evidence for x in a.checks)


def test_one_failing_comparison_makes_the_claim_not_reproduced(tmp_path: Path) -> None:
    def one_baseline_wins(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
        cols = paper_like(method, house, seed, f)
        if method == "nav-rbd-a2c" and house == "house-II":
            cols = paper_like("gvdn-a", "house-II", seed, f)
            cols["success_rate"] = np.clip(cols["success_rate"] + 0.05, 0, 1)
        return cols

    claims = {c.key: c for c in check_claims(load_runs(write_grid(tmp_path, one_baseline_wins)))}
    a = claims["a"]
    assert a.verdict == NOT_REPRODUCED
    failing = [x.label for x in a.checks if x.verdict == NOT_REPRODUCED]
    assert failing == ["house-II: GVDN-A > Nav-RBD-A2C"]


def test_short_runs_scale_the_decline_point_and_say_so(tmp_path: Path) -> None:
    frames = np.arange(0, 100_001, 5000)

    def early_peak(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
        cols = paper_like(method, house, seed, f)
        cols["successful_dialogs_in_window"] = np.where(f > 0, 40 * np.exp(-f / 30_000) + seed, 0)
        return cols

    root = write_grid(tmp_path, early_peak, frames=frames)
    [d] = [c for c in check_claims(load_runs(root)) if c.key == "d"]
    assert d.verdict == REPRODUCED
    assert any("scaled to 42,857 frames" in note for note in d.notes)


# -- the report -------------------------------------------------------------------------------


def test_report_has_table_claims_pitfall_and_reference(tmp_path: Path) -> None:
    root = write_grid(tmp_path / "grid", paper_like)
    (root / "reproduce.json").write_text(
        '{"invocations": [{"command": "gvdn reproduce --out grid", "started": "2026-01-01T00:00:00",'
        ' "wall_seconds": 5400, "backend": "local", "workers": 2,'
        ' "runs": {"trained": 36, "skipped": 0, "failed": 0}}]}'
    )
    path = write_report(root, figures=["figures/fig2_success_rate.png"])
    text = path.read_text()
    assert path == root / "RESULTS.md"
    for needle in ("| GVDN-A |", "| Nav-DQN |", "6.7 %", "4.2 %", "`gvdn reproduce --out grid`",
                   "90.0 min", "95 % Student-t", "## The dialog-loop pitfall", "**reproduced**",
                   "![fig2_success_rate](figures/fig2_success_rate.png)"):  # fmt: skip
        assert needle in text, needle
    claims = text.split("| claim | verdict | measure |")[1].split("## The dialog")[0]
    assert "**not reproduced**" not in claims and "**inconclusive**" not in claims


def test_report_of_contrary_grid_says_not_reproduced(tmp_path: Path) -> None:
    text = render_report(load_runs(write_grid(tmp_path, contrary)))
    summary = text.split("## The paper's claims")[1].split("###")[0]
    assert summary.count("**not reproduced**") == 1 + 5  # the rule's sentence + five claims


def test_report_without_runs_is_a_config_error(tmp_path: Path) -> None:
    from gvdn.errors import ConfigError

    with pytest.raises(ConfigError, match="no runs"):
        render_report(load_runs(tmp_path))
    with pytest.raises(ConfigError, match="no such directory"):
        load_runs(tmp_path / "missing")
