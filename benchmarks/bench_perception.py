"""Time to compute a house's sightings and its default feature table (target: ≤ 2 s for
house-II on one core, issue 9).

Each measurement runs in a fresh process (nothing cached: house loading, GloVe's word index,
sightings, feature table), pinned to one CPU, and prints the seconds of each stage; the
figure that counts is ``sightings + features``. Usage::

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/bench_perception.py
    .venv/bin/python benchmarks/bench_perception.py --house house-I --repeat 5 --json
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CHILD = """
import json, sys, time
from gvdn.envs.step_throughput import pin_to_one_core
pin_to_one_core()
t0 = time.perf_counter()
from gvdn.world import load_house
from gvdn.world.features import feature_table
from gvdn.world.glove import embed
from gvdn.world.perception import sightings
house = load_house(sys.argv[1], verify=False)
t1 = time.perf_counter()
embed("sofa")  # GloVe's word index, loaded once per process whatever uses it first
t2 = time.perf_counter()
seen = sightings(house, sys.argv[2])
t3 = time.perf_counter()
table = feature_table(house, sys.argv[3], sys.argv[2])
t4 = time.perf_counter()
print(json.dumps({"load_house_s": t1 - t0, "glove_index_s": t2 - t1, "sightings_s": t3 - t2,
                  "features_s": t4 - t3, "sightings": len(seen), "feature_shape": table.shape}))
"""


def measure(house: str, perception: str, visual: str) -> dict[str, float]:
    """One fresh-process measurement."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, house, perception, visual],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def main(argv: list[str] | None = None) -> int:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--house", default="house-II")
    parser.add_argument("--perception", default="line-of-sight")
    parser.add_argument("--visual", default="scene")
    parser.add_argument("--repeat", type=int, default=3, help="fresh processes (median shown)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    runs = [measure(args.house, args.perception, args.visual) for _ in range(args.repeat)]
    keys = ("load_house_s", "glove_index_s", "sightings_s", "features_s")
    median = {k: round(statistics.median(r[k] for r in runs), 3) for k in keys}
    median["sightings_plus_features_s"] = round(median["sightings_s"] + median["features_s"], 3)
    result = {
        "house": args.house,
        "perception": args.perception,
        "visual": args.visual,
        "sightings": runs[0]["sightings"],
        "feature_shape": runs[0]["feature_shape"],
        "median_of": args.repeat,
        **median,
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"{args.house}, {args.perception}, {args.visual} features (one core, fresh process, "
            f"median of {args.repeat}):\n"
            f"  load house        {median['load_house_s']:.3f} s (not counted)\n"
            f"  GloVe word index  {median['glove_index_s']:.3f} s (not counted: any use of "
            "word vectors pays it once)\n"
            f"  sightings         {median['sightings_s']:.3f} s ({result['sightings']} sightings)\n"
            f"  feature table     {median['features_s']:.3f} s {tuple(result['feature_shape'])}\n"
            f"  sightings + features: {median['sightings_plus_features_s']:.3f} s (target ≤ 2 s)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
