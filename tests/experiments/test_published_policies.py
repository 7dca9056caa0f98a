"""Every published policy (docs/results/**/policy.pt) evaluates, on a fresh clone, to the success
rate of the last row of the metrics.csv committed beside it: each seed group's policies
evaluated together, as they were during training."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import pytest

from gvdn.dialog.visible import ORACLE
from gvdn.experiments.policies import POLICY_FILE, load_policy_group
from gvdn.experiments.runner import read_metrics

from ..conftest import REPO, requires_data

RESULTS = REPO / "docs" / "results"
POLICIES = sorted(RESULTS.rglob(POLICY_FILE))
BUDGET = 29_000_000


def _groups() -> dict[tuple[str, str], list[Path]]:
    """Runs by (condition folder, method and house): the seeds that trained as one group."""
    groups: dict[tuple[str, str], list[Path]] = defaultdict(list)
    for path in POLICIES:
        run = path.parent
        method_house = run.name.rsplit("__", 1)[0]
        groups[(str(run.parent.relative_to(REPO)), method_house)].append(run)
    return {k: sorted(v, key=lambda r: int(r.name.rsplit("__", 1)[1])) for k, v in groups.items()}


def _cells(path: Path) -> set[tuple[str, str]]:
    """The (method, house) cells of a published condition folder."""
    return {tuple(p.name.split("__")[:2]) for p in path.iterdir() if p.is_dir()}  # type: ignore[misc]


def test_policies_are_published() -> None:
    """Every run of the TC-Bot rerun has its policy, and so does seed 0 of every cell of both
    conditions of the paper's grid, retrained for it (docs/results/README.md: the published grid's
    own checkpoints were not kept); all within the size budget."""
    rerun = RESULTS / "runs" / "line-of-sight_scene_tcbot-dialog"
    runs = [p for p in rerun.iterdir() if p.is_dir()]
    assert len(runs) == 40 and all((run / POLICY_FILE).is_file() for run in runs)
    for condition in ("line-of-sight_scene", "annotated_semantic"):
        grid = _cells(RESULTS / "runs" / condition)
        retrained = RESULTS / "policies" / "runs" / condition
        assert len(grid) == 12 and _cells(retrained) == grid, condition
        for method, house in grid:
            assert (retrained / f"{method}__{house}__0" / POLICY_FILE).is_file()
    total = sum(p.stat().st_size for p in POLICIES)
    assert total < BUDGET  # docs/results/README.md: the size budget


@requires_data
@pytest.mark.parametrize("group", sorted(_groups()), ids=lambda g: f"{g[0]}/{g[1]}")
def test_a_published_policy_evaluates_to_its_last_row(group: tuple[str, str]) -> None:
    runs = _groups()[group]
    trainer = load_policy_group(runs)
    # a run trained before the information boundary logged its evaluations with the true
    # dialog success in its trigger and memory: its rows replay with that judgement
    result = trainer.evaluate(help_rule=ORACLE if trainer.trained_before_boundary else None)
    for i, run in enumerate(runs):
        last = read_metrics(run)[-1]
        assert trainer.frames == int(last["frames"])
        assert round(result.seed(i, len(runs)).success_rate, 6) == float(last["success_rate"]), run.name
