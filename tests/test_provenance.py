"""Every result file records the commit of the code that made it (`gvdn.provenance`)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from gvdn.provenance import source_commit, with_commit

REPO = Path(__file__).resolve().parents[1]


def test_the_commit_is_the_checkouts_head_or_the_version() -> None:
    commit = source_commit()
    if (REPO / ".git").exists() and shutil.which("git"):
        assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", commit), commit
    else:
        assert commit.startswith("gvdn ")


def test_with_commit_adds_it_and_keeps_a_recorded_one() -> None:
    assert with_commit({"a": 1}) == {"a": 1, "commit": source_commit()}
    assert with_commit({"commit": "abc"})["commit"] == "abc"


@pytest.mark.parametrize("script", ["bench_sb3_dialog.py", "policy_benchmark.py", "bench_sb3_dqn.py",
                                    "grid_cost.py", "grid_estimate.py", "compare_runs.py", "bench_env_step.py"])
def test_the_benchmark_scripts_that_write_results_record_the_commit(script: str) -> None:
    assert "commit" in (REPO / "benchmarks" / script).read_text()
