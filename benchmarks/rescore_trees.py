"""Re-score published results trees in place by today's one evaluation (docs/benchmark.md,
"One evaluation"; docs/design.md §17): every run's ``unseen.json`` on a named set with
committed files (each episode with its own noise seed; the ask-again trigger and the memory
with the robot's own judgement of its dialogs) and the tree's ``baselines.json``. Runs scored
on drawn houses (the 8-house experiment's own unseen houses) keep their figures: the noise rule
is about files.

    python benchmarks/rescore_trees.py docs/results/cross-house-r2r [TREE...] [--baselines-only]
        [--weights-from docs/results/cross-house]

``--weights-from``: a tree whose runs of the same condition and name hold the policies (the
8-house runs re-scored on R2R keep their weights where they were published). Run it from a
committed tree: every file records the commit it started from. Then ``gvdn plot TREE`` redraws
the report. Each house set's world is built once per process (`build_world`).
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from gvdn.benchmark.baselines import write_baselines
from gvdn.experiments.cross_house import UNSEEN_FILE, CrossHouseSpec, read_spec, write_unseen
from gvdn.experiments.policies import POLICY_FILE
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit
from gvdn.world.episode_sets import SET_SPLITS
from gvdn.world.house_sets import expand_houses


def _set_of(record: dict[str, object]) -> str | None:
    """The named set whose scans an ``unseen.json`` covers (None: drawn houses)."""
    for name in SET_SPLITS:
        if sorted(record.get("houses", [])) == sorted(expand_houses(name)):  # type: ignore[arg-type]
            return name
    return None


def rescore_baselines(tree: Path, commit: str) -> None:
    """The tree's ``baselines.json`` again (the scripts judge their dialogs as the robot can; a
    set's files play each episode's own noise, drawn houses their seed's stream, as before)."""
    data = read_spec(tree)
    if data is None:
        return
    spec = CrossHouseSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k != "experiment"})
    existing = json.loads((tree / "baselines.json").read_text()) if (tree / "baselines.json").is_file() else {}
    if existing.get("commit") == commit:  # re-scored already by this commit
        return
    started = time.perf_counter()
    record = write_baselines(tree, spec, seeds=spec.seeds)
    record["commit"] = commit
    atomic_write_text(tree / "baselines.json", json.dumps(record, indent=1) + "\n")
    rates = {k: round(sum(u["success_rate"] for u in v["unseen"]) / len(v["unseen"]), 4)
             for k, v in record["baselines"].items()}  # fmt: skip
    print(f"{tree}/baselines.json {rates} ({time.perf_counter() - started:.0f} s)", flush=True)


def rescore_runs(tree: Path, commit: str, weights: Path | None) -> None:
    """Every run of ``tree`` scored on a set with files: its ``unseen.json`` again."""
    runs = sorted(p.parent for p in tree.glob(f"runs/*/*/{UNSEEN_FILE}"))
    runs.sort(key=lambda r: (r.name.split("__")[1], r.parent.name, r.name))  # a house set's world once
    for run in runs:
        old = json.loads((run / UNSEEN_FILE).read_text())
        name = _set_of(old)
        if name is None:
            continue
        if old.get("commit") == commit:  # re-scored already by this commit (an interrupted call)
            continue
        borrowed = None
        source = None if weights is None else weights / "runs" / run.parent.name / run.name / POLICY_FILE
        if not (run / POLICY_FILE).is_file() and source is not None and source.is_file():
            borrowed = run / POLICY_FILE
            shutil.copyfile(source, borrowed)
        if not (run / POLICY_FILE).is_file() and not (run / "checkpoint.pt").is_file():
            # no published weights (only seed 0's were published then): its figure cannot be
            # re-scored, so it is withdrawn rather than left beside figures of another rule
            (run / UNSEEN_FILE).unlink()
            print(f"{run}: {old['success_rate']:.4f} withdrawn (no published policy to re-score)", flush=True)
            continue
        started = time.perf_counter()
        try:
            new = write_unseen(run, (name,), int(old["episodes"]), commit=commit)
        finally:
            if borrowed is not None:
                borrowed.unlink()
        print(f"{run}: {old['success_rate']:.4f} -> {new['success_rate']:.4f} "
              f"({time.perf_counter() - started:.0f} s)", flush=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trees", nargs="+", type=Path)
    parser.add_argument("--baselines-only", action="store_true")
    parser.add_argument("--weights-from", type=Path)
    args = parser.parse_args()
    commit = source_commit()
    if commit.endswith("+dirty"):
        raise SystemExit(f"rescore_trees: the tree has uncommitted changes ({commit}); commit first")
    for tree in args.trees:
        rescore_baselines(tree, commit)
        if not args.baselines_only:
            rescore_runs(tree, commit, args.weights_from)


if __name__ == "__main__":
    main()
