"""The number a user gets is the number we publish (docs/benchmark.md, "One evaluation"):
``gvdn evaluate RUN --house r2r-val-unseen --json`` prints a published run's ``unseen.json``
figure exactly, and `gvdn.benchmark.evaluate_set` agrees with it episode by episode.

Two published policies trained on r2r-train are checked here (their world is built once);
``python benchmarks/check_published_unseen.py`` checks every published policy with an
``unseen.json`` on a set with committed files the same way.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gvdn.benchmark import evaluate_set
from gvdn.cli import main
from gvdn.experiments.policies import load_policy

from .conftest import requires_all_scans

pytestmark = requires_all_scans
TREE = Path(__file__).resolve().parents[1] / "docs/results/cross-house-r2r/runs"
RUNS = ["line-of-sight_scene-no-appearance_ask-again/nav-rbd-a2c+memory__r2r-train__0",
        "line-of-sight_scene-no-appearance/nav-rbd-a2c__r2r-train__0"]  # fmt: skip


@pytest.mark.parametrize("run", RUNS)
def test_gvdn_evaluate_prints_the_published_unseen_figure(run: str, capsys: pytest.CaptureFixture[str]) -> None:
    run_dir = TREE / run
    published = json.loads((run_dir / "unseen.json").read_text())
    assert main(["evaluate", str(run_dir), "--house", "r2r-val-unseen", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert round(out["summary"]["success_rate"], 6) == published["success_rate"]
    assert round(out["summary"]["spl"], 6) == published["spl"]
    assert out["summary"]["episodes"] == published["episodes"] == 1100
    scored = evaluate_set(load_policy(run_dir), "r2r-val-unseen")
    assert [(r["target"], r["start_pose"], r["noise_seed"], r["success"], r["path"]) for r in scored["episodes"]] == [
        (r["target"], r["start_pose"], r["noise_seed"], r["success"], r["path"]) for r in out["episodes"]]
