"""Reading data files with one-line errors, and verifying them against the manifest."""

from __future__ import annotations

import hashlib
import json
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from gvdn.errors import ChecksumError, DataError


def read_text(path: Path) -> str:
    """Read a text file; a missing or unreadable file is a `DataError` naming it."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read ({exc})") from None


def read_bytes(path: Path) -> bytes:
    """Read a file's bytes; a missing or unreadable file is a `DataError` naming it."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except OSError as exc:
        raise DataError(f"{path}: cannot read ({exc})") from None


def read_json(path: Path) -> Any:
    """Parse a JSON file; malformed JSON is a `DataError` naming the file and the position."""
    return parse_json(path, read_text(path))


def parse_json(path: Path, text: str | bytes) -> Any:
    """Parse JSON read from ``path`` (named in the one-line error if it is malformed)."""
    try:
        if isinstance(text, bytes):
            text = text.decode("utf-8")
        return json.loads(text)
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: cannot read ({exc})") from None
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
