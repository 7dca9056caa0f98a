"""Atomic files: a run never leaves a half-written checkpoint or metrics file behind."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, fsync, then rename over it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def atomic_write_text(path: Path, text: str) -> None:
    """`atomic_write_bytes` for text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def save_torch(path: Path, state: dict[str, Any]) -> None:
    """torch.save, atomically."""
    buffer = io.BytesIO()
    torch.save(state, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def load_torch(path: Path) -> dict[str, Any]:
    """Load a checkpoint written by `save_torch` (tensors, numbers, strings and containers)."""
    return torch.load(path, map_location="cpu", weights_only=True)


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    """Rewrite a whole CSV atomically (the append of one row is a rewrite: files are small)."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: row[c] for c in columns})
    atomic_write_text(path, out.getvalue())


def read_csv(path: Path) -> list[dict[str, str]]:
    """All rows of a CSV as dicts of strings."""
    with path.open(newline="") as f:
        return list(csv.DictReader(f))
