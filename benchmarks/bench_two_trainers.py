"""Do two `gvdn train` processes on a 2-core machine slow each other down?

Runs one short `gvdn train` alone, then two of them at the same time (different
seeds, separate run directories), and prints each one's wall time and the ratio
(together / alone). Training pins torch to one thread (gvdn.agents.torch_setup), so
on 2 free cores the ratio should stay close to 1.0; a ratio near 2.0 would mean
the two processes fight over one core or over threads.

    python benchmarks/bench_two_trainers.py [--method nav-dqn] [--frames 150000]

Needs GVDN_DATA_DIR (or the user cache) like every other command.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _command(method: str, house: str, frames: int, seed: int, out: Path) -> list[str]:
    return [
        sys.executable, "-m", "gvdn", "train", "--method", method, "--house", house,
        "--frames", str(frames), "--eval-every", str(frames), "--seed", str(seed),
        "--out", str(out), "--no-progress",
    ]


def _run_together(commands: list[list[str]]) -> list[float]:
    """Start every command at once; return each one's wall time in seconds."""
    start = time.perf_counter()
    processes = [subprocess.Popen(c, stdout=subprocess.DEVNULL) for c in commands]
    ends = []
    for process in processes:
        if process.wait() != 0:
            raise SystemExit(f"error: {' '.join(process.args)} failed")
        ends.append(time.perf_counter() - start)
    return ends


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="nav-dqn")
    parser.add_argument("--house", default="house-I")
    parser.add_argument("--frames", type=int, default=150_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        alone = _run_together([_command(args.method, args.house, args.frames, 0, root / "alone")])[0]
        together = _run_together([
            _command(args.method, args.house, args.frames, seed, root / f"pair{seed}")
            for seed in (1, 2)
        ])
    print(json.dumps({
        "method": args.method, "house": args.house, "frames": args.frames,
        "alone_s": round(alone, 1), "together_s": [round(t, 1) for t in together],
        "slowdown": round(max(together) / alone, 3),
    }, indent=1))


if __name__ == "__main__":
    main()
