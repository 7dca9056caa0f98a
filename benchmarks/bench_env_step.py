"""Navigation step throughput (the figures of docs/benchmarks.md), without the CLI.

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/bench_env_step.py \
        [--house house-II] [--seconds 2] [--json]

Same measurements as ``gvdn bench`` (`gvdn.envs.step_throughput`), on one pinned core.
"""

from __future__ import annotations

import argparse
import json
import sys

from gvdn.cli.bench_cmd import navigation_table
from gvdn.provenance import with_commit
from gvdn.envs.step_throughput import (
    DEFAULT_HOUSE,
    DEFAULT_N_ENVS,
    DEFAULT_SECONDS,
    navigation_benchmark,
    pin_to_one_core,
)


def main() -> int:
    """Parse the options, measure, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--house", default=DEFAULT_HOUSE)
    parser.add_argument("--seconds", type=float, default=DEFAULT_SECONDS)
    parser.add_argument("--n-envs", type=int, nargs="+", default=list(DEFAULT_N_ENVS))
    parser.add_argument("--data-dir")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    cpu = pin_to_one_core()
    print(f"pinned to CPU {cpu}", file=sys.stderr)
    result = navigation_benchmark(args.house, args.seconds, args.n_envs, args.data_dir)
    print(json.dumps(with_commit(result), indent=2) if args.json else navigation_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
