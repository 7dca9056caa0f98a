"""Which code made a result: the git commit every result file records.

`source_commit` asks git about the checkout the imported ``gvdn`` package lives in; outside a
git checkout (an installed wheel, an unpacked sdist) it falls back to the package version, so
a result file always says where it came from. ``+dirty`` marks uncommitted changes to tracked
files, which the commit alone does not describe.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path
from typing import Any

import gvdn

_ROOT = Path(gvdn.__file__).resolve().parents[1]


@functools.cache
def source_commit() -> str:
    """``<40-hex commit>`` (``+dirty`` with uncommitted changes), else ``gvdn <version>``."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=_ROOT, capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=_ROOT,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return f"gvdn {gvdn.__version__}"
    if len(head) != 40:
        return f"gvdn {gvdn.__version__}"
    return head + ("+dirty" if dirty else "")


def with_commit(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` with the ``commit`` that made it (`source_commit`), keeping an existing one."""
    return {**record, "commit": record.get("commit", source_commit())}
