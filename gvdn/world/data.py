"""Where the house data lives, and downloading it from its source repositories.

The data directory is, in order: an explicit ``--data-dir``, the ``GVDN_DATA_DIR`` environment
variable, then the user cache (``platformdirs.user_cache_dir("gvdn")/houses``).
`download` fills the cache from the addresses in the packaged manifest, verifying every sha256
and writing each file atomically, so a partial download never looks complete. A download
killed outright (``kill -9``) leaves its temporary ``.part`` files behind; the next download
into the same directory removes them (`_download_lock`).
"""

from __future__ import annotations

import contextlib
import fcntl
import http.client
import logging
import os
import re
import tempfile
import urllib.error
import urllib.request
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path
from typing import BinaryIO

import platformdirs

from gvdn.errors import ChecksumError, DownloadError, UnknownHouseError
from gvdn.world.files import manifest, sha256_of

log = logging.getLogger(__name__)

DATA_DIR_ENV = "GVDN_DATA_DIR"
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


@cache
def manifest_scans() -> tuple[str, ...]:
    """The scans the packaged manifest has files for (all 90 Matterport3D scans), sorted."""
    return tuple(sorted({s for s in map(_scan_of, manifest()) if s}))


def files_for(scans: Iterable[str] | None) -> list[str]:
    """Manifest paths (relative to the data directory) needed for these scans (None = all).

    A scan's own files (its connectivity graph and one REVERIE box file per viewpoint) plus
    every file the scans share (objpos, CVDN regions, the label lists, sstk metadata, ...).
    """
    wanted = None if scans is None else set(scans)
    if wanted is not None:
        missing = wanted - set(manifest_scans())
        if missing:
            raise UnknownHouseError(
                f"unknown scan {', '.join(map(repr, sorted(missing)))}: not one of the "
                f"{len(manifest_scans())} Matterport3D scans of the manifest"
            )
    out = []
    for relative in manifest():
        scan = _scan_of(relative)
        if wanted is None or scan is None or scan in wanted:
            out.append(relative)
    return sorted(out)


_PER_SCAN = re.compile(
    r"^(?:connectivity/([A-Za-z0-9]+)_connectivity\.json|BBox/([A-Za-z0-9]+)_\w+\.json)$"
)


def _scan_of(relative: str) -> str | None:
    """The scan a per-scan file belongs to; None for files shared by all scans (scans.txt too)."""
    match = _PER_SCAN.match(relative)
    return None if match is None else match.group(1) or match.group(2)


def download(
    scans: Iterable[str] | None = None,
    dest: str | Path | None = None,
    *,
    mirror: str | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    jobs: int = 1,
) -> list[Path]:
    """Download the public files for some scans (None = all 90) into ``dest``.

    Args:
        scans: scan ids; None for every file of the manifest (all 90 scans, 10,667 files).
        dest: the data directory to fill; default the user cache.
        mirror: a base URL serving the data-directory layout (e.g. ``http://127.0.0.1:8000``)
            instead of the source repositories; used by tests and offline mirrors.
        progress: called as ``progress(relative_path, index, total)`` before each file.
        jobs: files fetched at once (``1``: strictly in sorted order). Thousands of small
            files are latency-bound, so the CLI fetches several at a time; each file is
            still written atomically and verified on its own.

    Returns:
        The paths of the files now present (already-complete files are not fetched again),
        in sorted order.

    Raises:
        DownloadError: a file could not be fetched.
        ChecksumError: a fetched file's sha256 differs from the manifest (nothing is kept).
    """
    root = Path(dest).expanduser() if dest is not None else cache_dir()
    entries = manifest()
    todo = files_for(scans)

    def fetch(i: int, relative: str) -> Path:
        if progress is not None:
            progress(relative, i, len(todo))
        target = root / relative
        entry = entries[relative]
        if not (target.exists() and sha256_of(target) == entry["sha256"]):
            url = f"{mirror.rstrip('/')}/{relative}" if mirror else entry["url"]
            _fetch_atomically(url, target, entry["sha256"])
        return target

    folders = {root, *((root / relative).parent for relative in todo)}
    new = sorted({d for f in folders for d in (f, *f.parents) if not d.exists()},
                 key=lambda d: len(d.parts), reverse=True)  # fmt: skip
    try:
        with _download_lock(root):
            if jobs <= 1:
                return [fetch(i, relative) for i, relative in enumerate(todo)]
            with ThreadPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(fetch, i, relative) for i, relative in enumerate(todo)]
                try:
                    return [f.result() for f in futures]
                except BaseException:
                    for f in futures:  # files in flight finish (atomically); the rest never start
                        f.cancel()
                    raise
    except BaseException:
        _remove_empty(new)
        raise


def _remove_empty(folders: Sequence[Path]) -> None:
    """Remove the folders a failed download created and left empty, deepest first: an empty
    ``BBox/`` must not look like a data directory begun (its files are all that count)."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:  # holds a file (fetched before the failure), or was never made
            pass


@contextlib.contextmanager
def _download_lock(root: Path) -> Iterator[None]:
    """Hold a shared ``flock`` on the data directory while downloading into it.

    A download that gets the lock exclusively is the only one running, so every ``.part``
    file there was left by a killed one: it removes them first. With another download
    running it removes nothing (those files are live).
    """
    root.mkdir(parents=True, exist_ok=True)
    fd = os.open(root, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log.info("another download into %s is running: its .part files stay", root)
        else:
            for stale in root.rglob(".*.part"):
                stale.unlink(missing_ok=True)
                log.info("removed %s (left by a killed download)", stale)
        fcntl.flock(fd, fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)  # releases the lock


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
        if str(exc.reason).startswith(urllib.request.HTTPRedirectHandler.inf_msg):
            return f"too many redirects (HTTP {exc.code}), a redirect loop"
        return " ".join(f"HTTP {exc.code} {exc.reason}".split())
    reason = getattr(exc, "reason", None) or str(exc) or type(exc).__name__
    return " ".join(str(reason).split())
