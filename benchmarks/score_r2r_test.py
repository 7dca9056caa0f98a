"""Score runs once on R2R's held-out ``r2r-test`` scans (their committed episodes) and the
scripted baselines beside them: the last step of issue 29, for the variant chosen on
``r2r-val-unseen``. Writes one JSON (SR, SPL, per house, the dialogs) per run and baseline.

    python benchmarks/score_r2r_test.py RUN_DIR... --out docs/results/cross-house-r2r/r2r-test.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gvdn.benchmark import set_episodes
from gvdn.benchmark.baselines import score_baseline
from gvdn.experiments.cross_house import rounded_json, spl_per_house
from gvdn.experiments.policies import load_policy
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit
from gvdn.world.house_sets import expand_houses

SET = "r2r-test"


def record(result: object, names: list[str]) -> dict[str, object]:
    r = result
    return {"success_rate": round(r.success_rate, 6), "spl": round(r.mean("spl"), 6),  # type: ignore[attr-defined]
            "per_house": {h: None if v is None else round(v, 6) for h, v in r.per_house(names).items()},  # type: ignore[attr-defined]
            "spl_per_house": spl_per_house(r, names), **rounded_json(r.dialog_summary())}  # type: ignore[attr-defined]  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    names = expand_houses(SET)
    out: dict[str, object] = {"houses": SET, "episodes_per_seed": 100 * len(names), "commit": source_commit(), "runs": {}}
    for run in args.runs:
        policy = load_policy(run)
        result = policy.evaluate_on(names, episode_sets=set_episodes(SET))
        out["runs"][run.name] = record(result, names)  # type: ignore[index]
        print(run.name, out["runs"][run.name]["success_rate"], flush=True)  # type: ignore[index]
    out["baselines"] = {}
    for name in ("random", "ask-new-viewpoint", "oracle-dialog"):
        result = score_baseline(name, SET)
        out["baselines"][name] = [record(result.seed(i, 3), names) for i in range(3)]  # type: ignore[index]
    atomic_write_text(args.out, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
