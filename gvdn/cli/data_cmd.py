"""``gvdn data download``: fetch the public house files into the cache; ``gvdn data where``:
the data directory in use. Options: `gvdn.cli.parsers.data_args`."""

from __future__ import annotations

import argparse
import sys
import threading

from gvdn.world.data import cache_dir, download, resolve_data_dir
from gvdn.world.loaders import HOUSE_SCANS, resolve_scan


def run_download(args: argparse.Namespace) -> int:
    """Download the files."""
    scans = None if args.all else [resolve_scan(h)[1] for h in args.houses or HOUSE_SCANS]

    lock = threading.Lock()

    def progress(relative: str, i: int, total: int) -> None:
        with lock:
            print(f"[{i + 1}/{total}] {relative}", file=sys.stderr)

    paths = download(scans, args.dest, mirror=args.mirror, progress=progress, jobs=args.jobs)
    print(f"{len(paths)} files verified in {args.dest or cache_dir()}")
    return 0


def run_where(args: argparse.Namespace) -> int:
    """Print the data directory."""
    print(resolve_data_dir(args.data_dir))
    return 0
