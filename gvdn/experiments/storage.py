"""Atomic files: a run never leaves a half-written checkpoint or metrics file behind.

Checkpoints carry their own sha256 (`save_torch`): the file is a torch file holding
``{"format": "gvdn-checkpoint", "version": 2, "sha256": ..., "payload": <uint8 tensor>}``,
the payload being the ``torch.save`` bytes of the state. `load_torch` checks the digest, loads
tensors, numbers and strings only, and refuses non-finite floating-point tensors; every
failure is one `CheckpointError` line naming the file. A checkpoint written before digests
(the state itself at the top level) still loads, with the finite check only.
"""

from __future__ import annotations

import csv
import hashlib
import io
import logging
import math
import os
import pickle
import shutil
import stat
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import torch

from gvdn.errors import CheckpointError, DataError, first_line
from gvdn.world.files import CHECKPOINT_LIMIT, METRICS_LIMIT, decode, read_limited

log = logging.getLogger(__name__)

CHECKPOINT_FORMAT = "gvdn-checkpoint"
CHECKPOINT_VERSION = 2
"""1: the state at the top level, no digest; 2: the state's bytes with their sha256"""


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, fsync, then rename over it.

    Only a regular file (or a new path) is replaced: a FIFO or a character device
    (``/dev/null``, a terminal) is written to directly, as a shell's ``>`` would, since
    replacing it would destroy what the user pointed us at; a directory or any other special
    file is refused. Any `OSError` (a full disk, a read-only directory) is a `DataError`
    naming the file, and the old file stays whole.

    Raises:
        DataError: ``path`` cannot be written.
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise DataError(f"{path}: cannot write ({exc.strerror or exc})") from None
    if mode is not None and not stat.S_ISREG(mode):
        _write_special(path, mode, data)
        return
    try:
        _replace(path, lambda f: f.write(data))
    except OSError as exc:
        raise DataError(f"{path}: cannot write ({exc.strerror or exc})") from None


def atomic_copy(source: Path, path: Path) -> None:
    """``shutil.copyfile`` whole or not at all: streamed into a temporary file beside ``path``,
    fsynced and renamed over it (a full disk leaves the old copy whole, never a cut one).

    Raises:
        DataError: ``source`` cannot be read or ``path`` written (named).
    """
    try:
        src = open(source, "rb")  # noqa: SIM115 (closed below; a read failure names the source)
    except OSError as exc:
        raise DataError(f"{source}: cannot read ({exc.strerror or exc})") from None
    with src:
        try:
            _replace(path, lambda f: shutil.copyfileobj(src, f, 1 << 20))
        except OSError as exc:
            raise DataError(f"{path}: cannot write ({exc.strerror or exc})") from None


def _replace(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """The temporary file that ``write`` fills, fsynced, renamed over ``path`` (removed on any
    failure)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def _write_special(path: Path, mode: int, data: bytes) -> None:
    """Write straight into a FIFO or character device; refuse other non-regular files."""
    if stat.S_ISDIR(mode):
        raise DataError(f"{path}: cannot write a file there: it is a directory")
    if not (stat.S_ISFIFO(mode) or stat.S_ISCHR(mode)):
        raise DataError(f"{path}: refusing to replace a special file (not a regular file, "
                        "a FIFO or a character device)")  # fmt: skip
    try:
        with open(path, "wb") as f:  # no O_CREAT race: it exists and is not ours to replace
            f.write(data)
    except OSError as exc:
        raise DataError(f"{path}: cannot write ({exc.strerror or exc})") from None


def remove_stale_temporaries(directory: Path, names: Sequence[str]) -> list[Path]:
    """Remove the temporary files that `atomic_write_bytes` of these file names left in
    ``directory`` when its process was killed outright (``kill -9`` between the write and the
    rename); return them. Call it only where no other process writes those files."""
    removed = []
    for name in names:
        for tmp in directory.glob(f".{name}.*.tmp"):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def atomic_write_text(path: Path, text: str) -> None:
    """`atomic_write_bytes` for text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def save_torch(path: Path, state: dict[str, Any]) -> None:
    """torch.save with the state's sha256 beside it in the file, atomically."""
    inner = io.BytesIO()
    torch.save(state, inner)
    payload = inner.getvalue()
    outer = io.BytesIO()
    torch.save({"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
                "sha256": hashlib.sha256(payload).hexdigest(),
                "payload": torch.frombuffer(bytearray(payload), dtype=torch.uint8)},
               outer)  # fmt: skip
    atomic_write_bytes(path, outer.getvalue())


def load_torch(path: Path) -> dict[str, Any]:
    """A checkpoint written by `save_torch`, its digest checked and its floats finite.

    Raises:
        CheckpointError: the file is missing, unreadable, not a checkpoint, holds Python
            objects other than tensors, numbers, strings and containers, fails its sha256,
            or holds NaN or infinite values.
    """
    try:
        raw = read_limited(path, CHECKPOINT_LIMIT, "checkpoint")
    except DataError as exc:
        raise CheckpointError(str(exc)) from None
    if not raw:
        raise CheckpointError(f"{path}: not a readable checkpoint (the file is empty)")
    if not raw.startswith((b"PK\x03\x04", b"\x80")):  # a torch zip, or torch's legacy pickle
        raise CheckpointError(f"{path}: not a readable checkpoint (not a file torch.save wrote)")
    outer = _torch_load(io.BytesIO(raw), path)
    if isinstance(outer, dict) and outer.get("format") == CHECKPOINT_FORMAT:
        payload, stored = outer.get("payload"), outer.get("sha256")
        if not (isinstance(payload, torch.Tensor) and payload.dtype == torch.uint8
                and isinstance(stored, str)):  # fmt: skip
            raise CheckpointError(f"{path}: a malformed checkpoint (no payload or digest)")
        data = payload.numpy().tobytes()
        actual = hashlib.sha256(data).hexdigest()
        if actual != stored:
            raise CheckpointError(
                f"{path}: the checkpoint is corrupted (its sha256 is {actual[:12]}…, "
                f"{stored[:12]}… was stored with it)"
            )
        state = _torch_load(io.BytesIO(data), path)
    else:
        state = outer  # written before checkpoints carried a digest: the finite check only
        log.info("%s: a checkpoint without a digest (written before version 2)", path)
    if not isinstance(state, dict):
        raise CheckpointError(f"{path}: not a checkpoint (it holds a {type(state).__name__})")
    bad = non_finite(state)
    if bad is not None:
        raise CheckpointError(
            f"{path}: the checkpoint holds NaN or infinite values (in {bad}); a corrupted "
            "file or a diverged run: refusing it"
        )
    return state


def _torch_load(source: io.BytesIO, path: Path) -> Any:
    """torch.load of tensors, numbers, strings and containers only; a failure names ``path``."""
    try:
        return torch.load(source, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        if "weights only" in str(exc).lower():  # torch's refusal of other Python objects
            raise CheckpointError(
                f"{path}: refused: it holds Python objects other than tensors, numbers and "
                "strings (not a checkpoint that gvdn wrote), and loading it could run code"
            ) from None
        raise CheckpointError(f"{path}: not a readable checkpoint ({first_line(exc)})") from None
    except Exception as exc:  # torch raises RuntimeError, EOFError, KeyError... on a bad file
        reason = first_line(exc).split(". ")[0]  # torch's advice after the first sentence
        raise CheckpointError(f"{path}: not a readable checkpoint ({reason})") from None


_ISFINITE_DTYPES = (torch.float16, torch.bfloat16, torch.float32, torch.float64)


def non_finite(state: Any, where: str = "") -> str | None:
    """The key path of the first floating-point tensor, array or number holding NaN or ±inf,
    else None."""
    if isinstance(state, dict):
        items = state.items()
    elif isinstance(state, list | tuple):
        items = enumerate(state)
    else:
        if isinstance(state, torch.Tensor) and (state.is_floating_point() or state.is_complex()):
            if state.is_floating_point() and state.dtype not in _ISFINITE_DTYPES:
                state = state.to(torch.float32)  # float8 has no isfinite kernel
            return None if bool(torch.isfinite(state).all()) else where or "the state"
        if isinstance(state, np.ndarray) and state.dtype.kind in "fc":
            return None if bool(np.isfinite(state).all()) else where or "the state"
        if isinstance(state, float | np.floating) and not math.isfinite(state):
            return where or "the state"
        return None
    for key, value in items:
        bad = non_finite(value, f"{where}.{key}" if where else str(key))
        if bad is not None:
            return bad
    return None


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    """Rewrite a whole CSV atomically (the append of one row is a rewrite: files are small)."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: row[c] for c in columns})
    atomic_write_text(path, out.getvalue())


def read_csv(path: Path) -> list[dict[str, str]]:
    """All rows of a CSV as dicts of strings; a row with fewer or more fields than the header
    (a file cut short, say) is a `DataError` naming the file, the line and the column."""
    text = decode(path, read_limited(path, METRICS_LIMIT, "CSV file"), "CSV file")
    reader = csv.DictReader(io.StringIO(text, newline=""))
    rows = []
    try:
        for row in reader:
            if None in row:
                raise DataError(f"{path}: line {reader.line_num} has more fields than the header")
            missing = [k for k, v in row.items() if v is None]
            if missing:
                raise DataError(f"{path}: line {reader.line_num} is cut short (no value for "
                                f"{missing[0]}): a truncated file?")  # fmt: skip
            rows.append(row)
    except csv.Error as exc:
        raise DataError(f"{path}: line {reader.line_num}: malformed CSV ({exc})") from None
    return rows


def figure_bytes(fig: Any, fmt: str, **options: Any) -> bytes:
    """A matplotlib figure drawn in ``fmt`` (png, pdf) in memory, for `atomic_write_bytes`
    (here, below the reporting layer, so the demo draws its map the same way)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, **options)
    return buffer.getvalue()
