"""Where the house data lives, and downloading it from its source repositories.

The data directory is, in order: an explicit ``--data-dir``, the ``GVDN_DATA_DIR`` environment
variable, then the user cache (``platformdirs.user_cache_dir("gvdn")/houses``).
`download` fills the cache from the addresses in the packaged manifest, verifying every sha256
and writing each file atomically, so a partial download never looks complete.
"""

from __future__ import annotations

import http.client
import logging
import os
import tempfile
import urllib.error
import urllib.request
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO

import platformdirs

from gvdn.errors import ChecksumError, DownloadError, UnknownHouseError
from gvdn.world.files import manifest, sha256_of

log = logging.getLogger(__name__)

DATA_DIR_ENV = "GVDN_DATA_DIR"
SHARED_FILES_SCAN = "*"
DOWNLOAD_TIMEOUT_S = 60.0


def cache_dir() -> Path:
    """The user cache directory for house data."""
    return Path(platformdirs.user_cache_dir("gvdn")) / "houses"


def resolve_data_dir(data_dir: str | Path | None = None) -> Path:
    """Return the data directory: the argument, else ``$GVDN_DATA_DIR``, else the cache."""
    if data_dir is not None:
        return Path(data_dir).expanduser()
    env = os.environ.get(DATA_DIR_ENV)
    if env:
        return Path(env).expanduser()
    return cache_dir()


def files_for(scans: Iterable[str] | None) -> list[str]:
    """Manifest paths (relative to the data directory) needed for these scans (None = all)."""
    wanted = None if scans is None else set(scans)
    out = []
    for relative in manifest():
        scan = _scan_of(relative)
        if wanted is None or scan is None or scan in wanted:
            out.append(relative)
    if wanted is not None:
        listed = {s for s in map(_scan_of, manifest()) if s}
        missing = wanted - listed
        if missing:
            raise UnknownHouseError(f"no files listed for scan(s) {', '.join(sorted(missing))}")
    return sorted(out)


def _scan_of(relative: str) -> str | None:
    """The scan a per-scan file belongs to; None for files shared by all scans."""
    top, _, name = relative.partition("/")
    if top in ("connectivity", "BBox"):
        return name.split("_", 1)[0]
    return None


def download(
    scans: Iterable[str] | None = None,
    dest: str | Path | None = None,
    *,
    mirror: str | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[Path]:
    """Download the public files for some scans (None = both houses) into ``dest``.

    Args:
        scans: scan ids; None for every file of the manifest.
        dest: the data directory to fill; default the user cache.
        mirror: a base URL serving the data-directory layout (e.g. ``http://127.0.0.1:8000``)
            instead of the source repositories; used by tests and offline mirrors.
        progress: called as ``progress(relative_path, index, total)`` before each file.

    Returns:
        The paths of the files now present (already-complete files are not fetched again).

    Raises:
        DownloadError: a file could not be fetched.
        ChecksumError: a fetched file's sha256 differs from the manifest (nothing is kept).
    """
    root = Path(dest).expanduser() if dest is not None else cache_dir()
    entries = manifest()
    todo = files_for(scans)
    out = []
    for i, relative in enumerate(todo):
        if progress is not None:
            progress(relative, i, len(todo))
        target = root / relative
        entry = entries[relative]
        if target.exists() and sha256_of(target) == entry["sha256"]:
            out.append(target)
            continue
        url = f"{mirror.rstrip('/')}/{relative}" if mirror else entry["url"]
        _fetch_atomically(url, target, entry["sha256"])
        out.append(target)
    return out


def _fetch_atomically(url: str, target: Path, sha256: str) -> None:
    """Fetch into a temporary file beside the target, verify, then rename into place.

    The temporary name (``.<name>.<random>.part``) is never a name the loader reads, and it
    is removed on every failure, so a partial or corrupt file never appears as the target.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as out:
            _stream(url, out)
            out.flush()
            os.fsync(out.fileno())
        actual = sha256_of(tmp)
        if actual != sha256:
            raise ChecksumError(
                f"{url}: sha256 mismatch (expected {sha256[:12]}…, got {actual[:12]}…)"
            )
        os.replace(tmp, target)
        log.info("downloaded %s", target)
    finally:
        tmp.unlink(missing_ok=True)


def _stream(url: str, out: BinaryIO) -> None:
    """Copy the body at ``url`` into ``out``; a short body (the server died) is an error."""
    try:
        with urllib.request.urlopen(url, timeout=DOWNLOAD_TIMEOUT_S) as response:
            expected = response.headers.get("Content-Length")
            written = 0
            for chunk in iter(lambda: response.read(1 << 16), b""):
                out.write(chunk)
                written += len(chunk)
    except (urllib.error.URLError, http.client.HTTPException, OSError, ValueError) as exc:
        raise DownloadError(f"{url}: download failed ({_reason(exc)})") from None
    if expected is not None and expected.isdigit() and written != int(expected):
        raise DownloadError(f"{url}: connection closed after {written} of {expected} bytes")


def _reason(exc: Exception) -> str:
    """A short reason: the HTTP status, the socket error, or the exception's name.

    (IncompleteRead, an HTTPException, is what newer Pythons raise on a short body.)
    """
    if isinstance(exc, urllib.error.HTTPError):
        return f"HTTP {exc.code} {exc.reason}"
    reason = getattr(exc, "reason", None) or str(exc) or type(exc).__name__
    return " ".join(str(reason).split())
