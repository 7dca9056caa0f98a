"""Check that every published policy with an ``unseen.json`` on a set with committed files
re-scores to its figure exactly by the one evaluation (`Policy.evaluate_on(SET)`, what
``gvdn evaluate RUN --house SET`` prints; tests/test_published_unseen.py checks two of them
in ``make test``). Prints one line per run and exits 1 on any difference.

    python benchmarks/check_published_unseen.py [docs/results]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from gvdn.experiments.policies import POLICY_FILE, load_policy
from gvdn.world.episode_sets import SET_SPLITS
from gvdn.world.house_sets import expand_houses


def main() -> int:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/results")
    sets = {name: sorted(expand_houses(name)) for name in SET_SPLITS}
    runs = sorted(p.parent for p in root.glob("**/unseen.json") if (p.parent / POLICY_FILE).is_file())
    runs.sort(key=lambda r: (r.name.split("__")[1], str(r)))  # a house set's world once
    bad = 0
    for run in runs:
        published = json.loads((run / "unseen.json").read_text())
        name = next((n for n, scans in sets.items() if sorted(published.get("houses", [])) == scans), None)
        if name is None:
            continue
        result = load_policy(run).evaluate_on(name)
        ok = round(result.success_rate, 6) == published["success_rate"]
        bad += not ok
        print(f"{'ok ' if ok else 'DIFF'} {run}: {published['success_rate']} vs {round(result.success_rate, 6)}", flush=True)
    print(f"{len(runs)} runs, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
