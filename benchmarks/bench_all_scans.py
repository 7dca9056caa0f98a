"""Loading all 90 Matterport3D scans: time on one core and memory of their tables in one process.

    GVDN_DATA_DIR=../shared/data/matterport/raw .venv/bin/python benchmarks/bench_all_scans.py \
        [--features semantic|none] [--json]

Side by side with an older commit (whose loader may fail on some scans and lack
``load_houses``): export its package and run the same command on both trees, e.g.

    git archive 5f67511 gvdn | tar -x -C /tmp/old
    for tree in /tmp/old .; do PYTHONPATH=$tree .venv/bin/python \
        benchmarks/bench_all_scans.py --features none --no-verify --skip-failing \
        --exclude cV4RVeZvu5T,gTV8FGcVJC9,gxdoqLR6rwA; done

Builds, for every scan, what an environment needs: the `House` (files read and sha256-checked
against the manifest), the transition table, the docs/design.md §3 targets with their distance tables,
and (unless ``--features none``) the visual feature table of the given provider. Each phase
is timed as CPU time of this process (pinned to one core, so other users of the machine do
not count) and as wall time. Memory is the peak resident set of the process, with the bytes
of the tables themselves. The figures of docs/data.md come from this script.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from gvdn.envs.step_throughput import pin_to_one_core
from gvdn.errors import ConfigError
from gvdn.world.features import feature_table
from gvdn.world.house import House
from gvdn.world.loaders import load_house
from gvdn.world.navigation import transitions
from gvdn.world.task import choose_targets

GIB = 1024**3


def timed(step: Callable[[], Any]) -> tuple[Any, float, float]:
    """(result, CPU seconds, wall seconds) of one call."""
    cpu, wall = time.process_time(), time.perf_counter()
    result = step()
    return result, time.process_time() - cpu, time.perf_counter() - wall


def load_all(scans: list[str], data_dir: str | None, verify: bool, skip: bool) -> list[House]:
    """Every scan's house: through `load_houses` where this tree has it, else one by one."""
    try:
        from gvdn.world.loaders import load_houses
    except ImportError:  # an older tree
        load_houses = None
    if load_houses is not None and not skip:
        return load_houses(scans, data_dir, verify=verify)
    if load_houses is not None:
        return load_houses(scans, data_dir, verify=verify, on_error=lambda name, exc: None)
    out = []
    for scan in scans:
        try:
            out.append(load_house(scan, data_dir, verify=verify))
        except Exception:
            if not skip:
                raise
    return out


def scan_ids(data_dir: str | None) -> list[str]:
    """The 90 scan ids, from the data directory's ``connectivity/scans.txt``."""
    from gvdn.world.data import resolve_data_dir

    return (resolve_data_dir(data_dir) / "connectivity" / "scans.txt").read_text().split()


def all_targets(houses: list[House]) -> Counter[int]:
    """Targets of every house; how many houses get 0, 1, ... targets."""
    counts: Counter[int] = Counter()
    for house in houses:
        try:
            counts[len(choose_targets(house))] += 1
        except ConfigError:
            counts[0] += 1
    return counts


def table_bytes(houses: list[House]) -> int:
    """Bytes of the numpy tables cached on the houses (transitions, distances, features)."""
    total = 0
    for house in houses:
        for value in house.cache.values():
            arrays = [value] if isinstance(value, np.ndarray) else []
            if hasattr(value, "next_pose"):
                arrays = [value.next_pose]
            if isinstance(value, list):
                arrays = [a for t in value for a in (t.poses, t.distance, t.start_poses)]
            total += sum(a.nbytes for a in arrays)
    return total


def main() -> int:
    """Parse the options, measure, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir")
    parser.add_argument("--features", default="semantic", help="provider, or none")
    parser.add_argument("--no-verify", action="store_true", help="skip the sha256 checks")
    parser.add_argument("--exclude", default="", help="comma-separated scans to leave out")
    parser.add_argument(
        "--skip-failing", action="store_true", help="leave out scans that fail to load"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    cpu = pin_to_one_core()
    print(f"pinned to CPU {cpu}", file=sys.stderr)
    excluded = set(filter(None, args.exclude.split(",")))
    scans = [s for s in scan_ids(args.data_dir) if s not in excluded]

    phases: dict[str, tuple[float, float]] = {}
    houses, *phases["load (read, verify, derive)"] = timed(
        lambda: load_all(scans, args.data_dir, not args.no_verify, args.skip_failing)
    )
    _, *phases["transition tables"] = timed(lambda: [transitions(h) for h in houses])
    counts, *phases["targets and distance tables"] = timed(lambda: all_targets(houses))
    if args.features != "none":
        _, *phases[f"feature tables ({args.features})"] = timed(
            lambda: [feature_table(h, args.features) for h in houses]
        )
    result = {
        "houses": len(houses),
        "viewpoints": sum(h.n_viewpoints for h in houses),
        "poses": sum(h.n_poses for h in houses),
        "phases_cpu_s": {k: round(c, 2) for k, (c, _) in phases.items()},
        "phases_wall_s": {k: round(w, 2) for k, (_, w) in phases.items()},
        "total_cpu_s": round(sum(c for c, _ in phases.values()), 2),
        "total_wall_s": round(sum(w for _, w in phases.values()), 2),
        "table_bytes": table_bytes(houses),
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "houses_by_target_count": dict(sorted(counts.items(), reverse=True)),
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['houses']} houses, {result['viewpoints']} viewpoints, {result['poses']} poses")
    for name, (c, w) in phases.items():
        print(f"  {name:<32} {c:6.2f} s CPU  {w:6.2f} s wall")
    print(
        f"  {'total':<32} {result['total_cpu_s']:6.2f} s CPU  {result['total_wall_s']:6.2f} s wall"
    )
    print(f"tables {result['table_bytes'] / GIB:.3f} GiB, "
          f"peak resident memory {result['peak_rss_bytes'] / GIB:.2f} GiB")  # fmt: skip
    spread = ", ".join(f"{n} with {k}" for k, n in result["houses_by_target_count"].items())
    print(f"targets: {spread}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
