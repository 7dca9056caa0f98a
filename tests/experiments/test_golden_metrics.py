"""Training numbers are pinned: a short run of every method gives the stored metrics rows.

A refactor must not change what a run trains (docs/design.md §14 moved every rule to one place
and the numbers stayed). The rows in ``golden/metrics_procedural-0.json`` were written by the
code before that refactor, the main it was merged with (commit 769b75d; before that merge
the branch matched rows written by its branch point, 3d3a271, which had fewer columns), and
regenerated on 2026-12-24, when a seed's products were made to round alike alone and in a
group (docs/design.md §11): only learning logs moved, in the 6th digit (nav-rbd-a2c's entropy
and policy loss, the dialog TD loss of gvdn-d and gvdn-a); every column but ``wall_seconds``
must match exactly. A change that is meant to change the numbers regenerates the file and says so:

    PYTHONPATH=. python tests/experiments/test_golden_metrics.py --write
"""

from __future__ import annotations

import csv
import json
import sys
import tempfile
from pathlib import Path

import pytest

GOLDEN = Path(__file__).with_name("golden") / "metrics_procedural-0.json"
METHODS = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")


def run_rows(method: str, out: Path) -> list[dict[str, str]]:
    """A 2000-frame run of ``method`` on procedural-0 (seed 3), its metrics rows."""
    from gvdn.experiments.config import build_config
    from gvdn.experiments.runner import train

    config = build_config(method=method, house="procedural-0", seed=3, frames=2000, eval_every=1000,
                          eval_episodes=20)  # fmt: skip
    run = train(config, out / method)
    with (run / "metrics.csv").open() as f:
        return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in csv.DictReader(f)]


@pytest.mark.parametrize("method", METHODS)
def test_short_runs_give_the_stored_metrics(method: str, tmp_path: Path) -> None:
    golden = json.loads(GOLDEN.read_text())
    assert run_rows(method, tmp_path) == golden[method]


if __name__ == "__main__" and "--write" in sys.argv:
    with tempfile.TemporaryDirectory() as tmp:
        rows = {m: run_rows(m, Path(tmp)) for m in METHODS}
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"wrote {GOLDEN}")
