"""Reading data files with one-line errors, and verifying them against the manifest."""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
from collections.abc import Iterator
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from gvdn.errors import ChecksumError, DataError

KIB = 1024
MIB = 1024 * KIB
GIB = 1024 * MIB
CONFIG_LIMIT = 1 * MIB
"""a TOML config (a run's config.toml is about 3 kB)"""
SMALL_JSON_LIMIT = 16 * MIB
"""vocabulary.json, dialogs.json, reproduce.json, unseen.json and the like"""
DATA_LIMIT = 64 * MIB
"""one house data file (the largest of the 90 scans', REVERIE's objpos.json, is 2.7 MB)"""
EPISODES_LIMIT = 100 * MIB
"""a benchmark episode file (the committed ones are about 100 kB)"""
METRICS_LIMIT = 100 * MIB
"""a run's metrics.csv (one row per evaluation: about 100 kB for the paper's runs)"""
LOG_LIMIT = 1 * GIB
"""an operator log read back (the server rotates its log long before this)"""
CHECKPOINT_LIMIT = 8 * GIB
"""a checkpoint (replay buffers included: about 130 MB for the cross-house runs)"""
MAX_NESTING = 64
"""arrays and tables or objects nested at most this deep in a TOML or JSON file (ours: 5);
deeper is refused before parsing (the parsers recurse: ~900 levels is a RecursionError)"""
MAX_KEY_PARTS = 64
"""a TOML dotted key of at most this many parts (ours: 3), checked before parsing (tomllib
takes time quadratic in them: 30,000 parts, 30 s)"""

_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.S)
_TOML_SKIPPED = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*')
"""TOML strings and comments, whose brackets and dots are text"""
_DOTTED_KEY = re.compile(r'(?:[^\S\n]*[A-Za-z0-9_"-]*[^\S\n]*\.){%d}' % MAX_KEY_PARTS)
"""more than `MAX_KEY_PARTS` parts of a dotted key, its quoted parts already emptied"""
_BRACKET = re.compile(r"[\[\]{}]")


READ_CHUNK = 1 * MIB
"""`read_limited` reads in chunks of this size, so that memory follows what a file holds,
never the limit (``f.read(8 GiB + 1)`` reserves 8 GiB first: a MemoryError under ``ulimit -v``)"""


def read_limited(path: Path, limit: int, what: str = "file") -> bytes:
    """At most ``limit`` bytes of ``path``, read in chunks: a larger file (or one without a
    size, like ``/dev/zero``) is a `DataError` after reading ``limit + 1`` bytes, never more.

    Raises:
        DataError: missing, a directory, unreadable, or larger than ``limit`` (named).
    """
    try:
        with open(path, "rb") as f:
            chunks, total = [], 0
            while total <= limit:
                chunk = f.read(min(READ_CHUNK, limit + 1 - total))
                if not chunk:
                    break
                chunks.append(chunk)
                total += len(chunk)
            data = chunks[0] if len(chunks) == 1 else b"".join(chunks)
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise DataError(f"{path}: is a directory, not a {what}") from None
    except OSError as exc:
        raise DataError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise DataError(f"{path}: larger than {_size(limit)}, the limit for a {what}")
    return data


def bounded_lines(path: Path, f: Any, limit: int, what: str = "file") -> Iterator[str]:
    """The lines of an open text file, each read with ``readline(limit + 1)``: a line longer
    than ``limit`` (``/dev/zero`` has none) is a `DataError` after ``limit + 1`` characters,
    where iterating the file would read the whole "line" into memory first."""
    while line := f.readline(limit + 1):
        if len(line) > limit:
            raise DataError(f"{path}: a line longer than {_size(limit)}, not a {what}")
        yield line


def _size(n: int) -> str:
    for unit, size in (("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n >= size and n % size == 0:
            return f"{n // size} {unit}"
    return f"{n} bytes"


def decode(path: Path, data: bytes, what: str = "file") -> str:
    """UTF-8 text of a file's bytes; invalid UTF-8 is a `DataError` naming the byte offset."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: not UTF-8 text (byte {exc.start}), not a {what}") from None


def read_text(path: Path, limit: int = DATA_LIMIT, what: str = "data file") -> str:
    """Read a UTF-8 text file of at most ``limit`` bytes; a missing, unreadable, oversized or
    non-UTF-8 file is a `DataError` naming it."""
    return decode(path, read_limited(path, limit, what), what)


def read_bytes(path: Path, limit: int = DATA_LIMIT, what: str = "data file") -> bytes:
    """Read a file of at most ``limit`` bytes; a missing, unreadable or oversized file is a
    `DataError` naming it."""
    return read_limited(path, limit, what)


def read_json(path: Path, limit: int = DATA_LIMIT, what: str = "data file") -> Any:
    """Parse a JSON file of at most ``limit`` bytes; malformed JSON is a `DataError` naming
    the file and the position."""
    return parse_json(path, read_text(path, limit, what))


def check_structure(path: Path | str, text: str, what: str = "JSON file", toml: bool = False) -> None:
    """Refuse, before parsing, a JSON or TOML text nested deeper than `MAX_NESTING` or (TOML)
    with a dotted key of more than `MAX_KEY_PARTS` parts: one line naming ``path``.

    Raises:
        DataError: naming the file, the depth or the key's length and the limit.
    """
    bare = (_TOML_SKIPPED if toml else _JSON_STRING).sub('""', text)
    depth = deepest = 0
    for m in _BRACKET.finditer(bare):
        depth += 1 if m.group() in "[{" else -1
        if depth > deepest:
            deepest = depth
            if deepest > MAX_NESTING:
                raise DataError(f"{path}: nested more than {MAX_NESTING} levels deep, the "
                                f"limit for a {what}")  # fmt: skip
    if toml and _DOTTED_KEY.search(bare):
        raise DataError(f"{path}: a dotted key of more than {MAX_KEY_PARTS} parts, the limit "
                        f"for a {what}")  # fmt: skip


def parse_toml(path: Path | str, text: str, what: str = "TOML config") -> dict[str, Any]:
    """``tomllib.loads`` after `check_structure` (a `tomllib.TOMLDecodeError` is the caller's
    to word; a depth or key length over the limits is a `DataError` naming ``path``)."""
    check_structure(path, text, what, toml=True)
    try:
        return tomllib.loads(text)
    except RecursionError:  # a backstop: `check_structure` refuses such depths first
        raise DataError(f"{path}: nested too deeply, not a {what}") from None


def parse_json(path: Path, text: str | bytes) -> Any:
    """Parse JSON read from ``path`` (named in the one-line error if it is malformed, nested
    too deeply or holds an integer too long to read)."""
    try:
        if isinstance(text, bytes):
            text = text.decode("utf-8")
        check_structure(path, text)
        return json.loads(text)
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: cannot read ({exc})") from None
    except RecursionError:  # a backstop: `check_structure` refuses such depths first
        raise DataError(f"{path}: nested too deeply") from None
    except json.JSONDecodeError as exc:
        raise DataError(
            f"{path}: malformed JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
        ) from None


def sha256_of(path: Path) -> str:
    """Return the hex sha256 digest of a file."""
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


@cache
def manifest() -> dict[str, dict[str, Any]]:
    """The packaged manifest: path relative to the data directory → its entry.

    Each entry has repository, path, commit, url, sha256, bytes and licence. The file is a
    copy of ``shared/data/matterport/manifest.json`` (all 90 scans, 10,667 files; the 79 files
    of ``shared/data/houses/`` are among them); its ``raw/`` prefix is dropped here.
    """
    text = resources.files("gvdn.world").joinpath("manifest.json").read_text(encoding="utf-8")
    files = json.loads(text)["files"]
    return {entry["file"].removeprefix("raw/"): entry for entry in files}


def verify_file(data_dir: Path, relative: str, content: bytes | None = None) -> None:
    """Check a file (or its ``content``, already read) against the manifest's sha256.

    Files not in the manifest pass.
    """
    entry = manifest().get(relative)
    path = data_dir / relative
    if entry is None:
        return
    if content is not None:
        actual = hashlib.sha256(content).hexdigest()
    elif not path.exists():
        raise DataError(f"{path}: file not found")
    else:
        actual = sha256_of(path)
    if actual != entry["sha256"]:
        raise ChecksumError(
            f"{path}: sha256 mismatch (expected {entry['sha256'][:12]}…, got {actual[:12]}…)"
        )
