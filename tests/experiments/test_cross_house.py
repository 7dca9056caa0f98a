"""The cross-house experiment: train on train-split scans, test on val-split scans."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gvdn.cli import main
from gvdn.errors import ConfigError
from gvdn.experiments.cross_house import BASELINES_FILE, UNSEEN_FILE, load_spec
from gvdn.provenance import source_commit
from gvdn.reporting.evidence import check_tree

from ..conftest import DATA_DIR, REPO, requires_all_scans, requires_data

SPEC = REPO / "configs" / "cross-house.toml"


@requires_all_scans  # the split metadata and the spec's scans come with the 90-scan data
def test_the_committed_spec_trains_on_train_scans_and_tests_on_val_scans() -> None:
    import csv

    metadata = DATA_DIR / "sstk-metadata" / "matterport3d.csv"
    with metadata.open() as f:
        splits = {row["id"]: row["split"] for row in csv.DictReader(f)}
    for quick in (False, True):
        spec = load_spec(SPEC, quick=quick)
        assert {splits[s] for s in spec.train_houses} == {"train"}
        assert {splits[s] for s in spec.eval_houses} == {"val"}


def test_bad_specs_are_one_line_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[cross-house]\ntrain_houses = ["a"]\neval_houses = ["a"]\n')
    with pytest.raises(ConfigError, match="both a train and an eval house"):
        load_spec(bad)
    bad.write_text('[cross-house]\ntrain_houses = ["a"]\neval_houses = ["b"]\nsedes = 3\n')
    with pytest.raises(ConfigError, match="unknown cross-house field 'sedes'"):
        load_spec(bad)
    assert main(["reproduce", "--experiment", "nonsense", "--out", str(tmp_path)]) == 2


@requires_data
def test_quick_cross_house_reports_seen_and_unseen_success(tmp_path: Path) -> None:
    out = tmp_path / "cross"
    cmd = [sys.executable, "-m", "gvdn", "reproduce", "--experiment", str(SPEC), "--quick",
           "--out", str(out), "--data-dir", str(DATA_DIR), "--no-progress"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    runs = sorted(p for p in out.iterdir() if (p / "metrics.csv").exists())
    assert len(runs) == 4  # 2 methods × 2 seeds
    for run in runs:
        unseen = json.loads((run / UNSEEN_FILE).read_text())
        assert unseen["houses"] == ["8194nk5LbLH"] and unseen["episodes"] == 40
        rate = unseen["success_rate"]
        assert rate * 40 == pytest.approx(round(rate * 40))  # successes of 40 episodes
        assert unseen["per_house"] == {"8194nk5LbLH": rate}  # one unseen house: its rate
        assert unseen["commit"] == source_commit()
    report = (out / "RESULTS.md").read_text()
    assert "| Nav-A2C | 2 |" in report and "| GVDN-D | 2 |" in report
    assert "| method | seeds | seen SR | seen SPL | unseen SR | unseen SPL | SR drop |" in report
    assert all(0.0 <= json.loads((r / UNSEEN_FILE).read_text())["spl"] <= 1.0 for r in runs)
    # the scripted baselines on the same houses and episodes, as rows of the report
    baselines = json.loads((out / BASELINES_FILE).read_text())["baselines"]
    assert list(baselines) == ["random", "ask-new-viewpoint", "ask-new-viewpoint-oracle", "oracle-dialog"]
    assert all(len(b["seen"]) == len(b["unseen"]) == 2 for b in baselines.values())
    assert "| script: ask-new-viewpoint | 2 |" in report and "## Dialogs on the unseen houses" in report
    tree = tmp_path / "tree"
    assert main(["plot", str(out), "--publish", str(tree)]) == 0
    assert (tree / "experiment.json").is_file() and (tree / BASELINES_FILE).is_file()
    assert all(any(tree.glob(f"runs/*/{r.name}/{UNSEEN_FILE}")) for r in runs)  # runs/<condition>/
    assert check_tree(tree, tmp_path / "fresh") == []


@requires_all_scans
def test_the_full_specs_houses_pass_the_grids_house_check() -> None:
    """The full run's house is ``A,B,...``: the grid's up-front check must take each scan."""
    from gvdn.errors import GvdnError
    from gvdn.experiments.grid import check_houses

    spec = load_spec(SPEC)
    check_houses([spec.house], str(DATA_DIR))
    with pytest.raises(GvdnError, match="unknown house 'nowhere'"):
        check_houses([spec.house + ",nowhere"], str(DATA_DIR))


def test_a_spec_may_name_house_sets(tmp_path: Path) -> None:
    spec_file = tmp_path / "r2r.toml"
    spec_file.write_text('[cross-house]\ntrain_houses = "r2r-train"\neval_houses = "r2r-val-unseen"\n'
                         'methods = ["gvdn-a+memory"]\n')  # fmt: skip
    spec = load_spec(spec_file)
    assert spec.train_houses == ("r2r-train",) and spec.house == "r2r-train"
    assert spec.methods == ("gvdn-a+memory",)
    spec_file.write_text('[cross-house]\ntrain_houses = "r2r-train"\neval_houses = "r2r-val-unseen"\n'
                         'methods = ["gvdn-a+recall"]\n')  # fmt: skip
    with pytest.raises(ConfigError, match="unknown method 'gvdn-a\\+recall'"):
        load_spec(spec_file)


def test_the_setup_counts_the_scans_of_a_named_set() -> None:
    from gvdn.reporting.cross_house_report import houses_text

    assert houses_text(["r2r-train"], "train-split") == ("61 train-split scans", "`r2r-train` (61 scans)")
    assert houses_text(["r2r-val-unseen"], "val-split") == ("11 val-split scans", "`r2r-val-unseen` (11 scans)")
    assert houses_text(["r2r-train,procedural-0,procedural-1"], "train-split") == (
        "61 train-split scans and 2 procedural houses", "`r2r-train` (61 scans), `procedural-0`, `procedural-1`")
    assert houses_text(["8194nk5LbLH"], "val-split") == ("1 val-split scan", "`8194nk5LbLH`")
