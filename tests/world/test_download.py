"""`gvdn data download` against a local HTTP server on 127.0.0.1 serving the raw/ layout.

No test here touches the internet: every download goes through `mirror=` to a server in a
thread of this process (bounded: it shuts itself down after a deadline), and an autouse
guard fails any in-process request to another host.
"""

from __future__ import annotations

import functools
import http.server
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from gvdn.errors import ChecksumError, DataError, DownloadError, UnknownHouseError
from gvdn.world import data as data_mod
from gvdn.world import load_house
from gvdn.world.data import cache_dir, download, files_for, resolve_data_dir
from gvdn.world.files import manifest, sha256_of

SCAN_I, SCAN_II = "8194nk5LbLH", "JF19kD82Mey"
OBJPOS = "reverie/objpos.json"
CONN_I = f"connectivity/{SCAN_I}_connectivity.json"
SERVER_DEADLINE_S = 60.0


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Serves a directory; logs requests; can die midway through chosen files."""

    timeout = 10  # a stuck client cannot hold a handler thread for ever
    truncate: frozenset[str] = frozenset()
    requests: list[str]

    def log_message(self, format: str, *args: Any) -> None:  # quiet
        pass

    def do_GET(self) -> None:
        relative = self.path.lstrip("/")
        self.requests.append(relative)
        if relative in self.truncate:
            self._die_midway(Path(self.directory) / relative)
        else:
            super().do_GET()

    def _die_midway(self, path: Path) -> None:
        """Promise the whole file (Content-Length), send half, close the connection."""
        body = path.read_bytes()
        self.send_response(200)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body[: len(body) // 2])
        self.wfile.flush()
        self.close_connection = True
        self.connection.shutdown(socket.SHUT_RDWR)


@contextmanager
def serve(root: Path, truncate: frozenset[str] = frozenset()) -> Iterator[tuple[str, list[str]]]:
    """(base URL, request log) of a server for `root` on 127.0.0.1; stopped on exit or deadline."""
    requests: list[str] = []
    handler = type("Handler", (_Handler,), {"truncate": truncate, "requests": requests})
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(handler, directory=str(root))
    )
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05})
    thread.daemon = True
    thread.start()
    deadline = threading.Timer(SERVER_DEADLINE_S, server.shutdown)
    deadline.daemon = True
    deadline.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", requests
    finally:
        deadline.cancel()
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


@pytest.fixture(autouse=True)
def local_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail any request not aimed at 127.0.0.1, and keep time-outs short."""
    real = urllib.request.urlopen

    def guarded(url: Any, *args: Any, **kwargs: Any) -> Any:
        target = url if isinstance(url, str) else url.full_url
        assert target.startswith("http://127.0.0.1:"), f"test tried to reach {target}"
        return real(url, *args, **kwargs)

    monkeypatch.setattr(urllib.request, "urlopen", guarded)
    monkeypatch.setattr(data_mod, "DOWNLOAD_TIMEOUT_S", 10.0)


def leftovers(root: Path) -> list[Path]:
    """Temporary files a download might have left behind."""
    return [p for p in root.rglob("*") if p.is_file() and p.name.endswith(".part")]


def assert_nothing_corrupt(root: Path) -> None:
    """Every file present is complete and verified; no temporary file remains."""
    entries = manifest()
    assert leftovers(root) == []
    for path in root.rglob("*"):
        if path.is_file():
            relative = path.relative_to(root).as_posix()
            assert sha256_of(path) == entries[relative]["sha256"], relative


# The manifest -------------------------------------------------------------------------------


def test_packaged_manifest_equals_the_shared_one(data_dir: Path) -> None:
    packaged = json.loads((Path(data_mod.__file__).parent / "manifest.json").read_text())
    shared = json.loads((data_dir.parent / "manifest.json").read_text())
    assert packaged == shared
    assert [(f["file"], f["sha256"], f["url"]) for f in packaged["files"]] == [
        (f["file"], f["sha256"], f["url"]) for f in shared["files"]
    ]


def test_manifest_describes_the_raw_files(data_dir: Path) -> None:
    entries = manifest()
    on_disk = {p.relative_to(data_dir).as_posix() for p in data_dir.rglob("*") if p.is_file()}
    assert set(entries) == on_disk
    for relative, entry in entries.items():
        assert entry["url"] == (
            f"https://raw.githubusercontent.com/{entry['repository']}/{entry['commit']}/"
            f"{entry['path']}"
        )
        path = data_dir / relative
        assert (sha256_of(path), path.stat().st_size) == (entry["sha256"], entry["bytes"])


def test_files_for_a_house(data_dir: Path) -> None:
    files = files_for([SCAN_I])
    assert CONN_I in files
    assert sum(f.startswith(f"BBox/{SCAN_I}_") for f in files) == 20
    assert not any(SCAN_II in f for f in files)
    assert {OBJPOS, "mele/scan_to_node_to_room.pkl", "cvdn/house_region_to_panorama.json"} <= set(
        files
    )
    assert files_for(None) == sorted(manifest())
    with pytest.raises(UnknownHouseError):
        files_for(["ZZZZZZZZZZZ"])


# Downloads --------------------------------------------------------------------------------


def test_good_server_gives_identical_verified_files(
    data_dir: Path, tmp_path: Path, house_i: Any, house_ii: Any
) -> None:
    dest = tmp_path / "dest"
    with serve(data_dir) as (url, requests):
        paths = download(None, dest, mirror=url)
    assert sorted(requests) == sorted(manifest())
    assert sorted(p.relative_to(dest).as_posix() for p in paths) == sorted(manifest())
    for relative in manifest():
        assert (dest / relative).read_bytes() == (data_dir / relative).read_bytes(), relative
    assert_nothing_corrupt(dest)
    assert load_house("house-I", dest) == house_i
    assert load_house("house-II", dest) == house_ii


def test_rerun_after_a_good_download_fetches_nothing(data_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    calls: list[str] = []
    with serve(data_dir) as (url, requests):
        first = download([SCAN_I], dest, mirror=url)
        fetched = len(requests)
        again = download([SCAN_I], dest, mirror=url, progress=lambda r, i, n: calls.append(r))
        assert len(requests) == fetched == len(files_for([SCAN_I]))
    assert again == first
    assert calls == files_for([SCAN_I])  # progress still reports every file


def test_wrong_digest_keeps_nothing(data_dir: Path, tmp_path: Path) -> None:
    served = Path(shutil.copytree(data_dir, tmp_path / "served"))
    body = bytearray((served / CONN_I).read_bytes())
    body[200] ^= 0x01  # same length, different bytes
    (served / CONN_I).write_bytes(bytes(body))
    dest = tmp_path / "dest"
    with serve(served) as (url, _), pytest.raises(ChecksumError) as info:
        download([SCAN_I], dest, mirror=url)
    assert "\n" not in str(info.value) and CONN_I in str(info.value)
    assert "sha256 mismatch" in str(info.value)
    assert not (dest / CONN_I).exists()
    assert_nothing_corrupt(dest)


def test_server_dying_midway_leaves_nothing_half_written(
    data_dir: Path, tmp_path: Path, house_i: Any
) -> None:
    dest = tmp_path / "dest"
    with serve(data_dir, truncate=frozenset({OBJPOS})) as (url, _):
        with pytest.raises(DownloadError) as info:
            download([SCAN_I], dest, mirror=url)
    assert "\n" not in str(info.value) and OBJPOS in str(info.value)
    assert not (dest / OBJPOS).exists()
    assert_nothing_corrupt(dest)
    with pytest.raises(DataError, match="file not found"):  # the partial set is never used
        load_house("house-I", dest)

    with serve(data_dir) as (url, requests):  # a later good run completes only what is missing
        download([SCAN_I], dest, mirror=url)
    missing = [f for f in files_for([SCAN_I]) if f >= OBJPOS]  # files are fetched in order
    assert sorted(requests) == missing
    assert load_house("house-I", dest) == house_i


def test_missing_file_on_server_is_a_download_error(data_dir: Path, tmp_path: Path) -> None:
    served = Path(shutil.copytree(data_dir, tmp_path / "served"))
    (served / CONN_I).unlink()
    with serve(served) as (url, _), pytest.raises(DownloadError) as info:
        download([SCAN_I], tmp_path / "dest", mirror=url)
    message = str(info.value)
    assert CONN_I in message and ("404" in message or "Not Found" in message)
    assert leftovers(tmp_path / "dest") == []


def test_unreachable_mirror_is_a_download_error(tmp_path: Path) -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(DownloadError, match="download failed"):
        download([SCAN_I], tmp_path / "dest", mirror=f"http://127.0.0.1:{port}")
    assert leftovers(tmp_path / "dest") == []


def test_a_corrupt_local_file_is_replaced(data_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    with serve(data_dir) as (url, requests):
        download([SCAN_I], dest, mirror=url)
        (dest / CONN_I).write_text("[]")
        requests.clear()
        download([SCAN_I], dest, mirror=url)
    assert requests == [CONN_I]
    assert_nothing_corrupt(dest)


# Where the data is ----------------------------------------------------------------------------


LINUX_ONLY = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="platformdirs uses $XDG_CACHE_HOME on Linux"
)


@LINUX_ONLY
def test_data_directory_resolution_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("GVDN_DATA_DIR", raising=False)
    assert cache_dir() == tmp_path / "cache" / "gvdn" / "houses"
    assert resolve_data_dir() == cache_dir()
    monkeypatch.setenv("GVDN_DATA_DIR", str(tmp_path / "env"))
    assert resolve_data_dir() == tmp_path / "env"
    assert resolve_data_dir(tmp_path / "arg") == tmp_path / "arg"
    assert resolve_data_dir(str(tmp_path / "arg")) == tmp_path / "arg"


@LINUX_ONLY
def test_download_defaults_to_the_cache(
    data_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("GVDN_DATA_DIR", raising=False)
    with serve(data_dir) as (url, _):
        download([SCAN_II], mirror=url)
    assert load_house("house-II").n_viewpoints == 50  # found through the cache


# The CLI ----------------------------------------------------------------------------------


def run_gvdn(*args: str, home: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "GVDN_DATA_DIR"}
    env["XDG_CACHE_HOME"] = str(home / "cache")  # never the user's real cache
    return subprocess.run(
        [sys.executable, "-m", "gvdn", *args], capture_output=True, text=True, env=env, timeout=120
    )


def test_cli_download_then_houses(data_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    with serve(data_dir) as (url, requests):
        done = run_gvdn(
            "data", "download", "--mirror", url, "--dest", str(dest), "--house", "house-I",
            home=tmp_path,
        )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert sorted(requests) == files_for([SCAN_I])
    assert f"{len(files_for([SCAN_I]))} files verified in {dest}" in done.stdout
    assert not (dest / f"connectivity/{SCAN_II}_connectivity.json").exists()

    shown = run_gvdn(
        "houses", "--data-dir", str(dest), "--house", "house-I", "--json", home=tmp_path
    )
    assert shown.returncode == 0, shown.stderr
    (house,) = json.loads(shown.stdout)["houses"]
    assert (house["name"], house["viewpoints"], house["objects"]) == ("house-I", 20, 200)


def test_cli_download_failure_is_one_error_line(data_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    with serve(data_dir, truncate=frozenset({OBJPOS})) as (url, _):
        done = run_gvdn(
            "data", "download", "--mirror", url, "--dest", str(dest), "--house", "house-I",
            home=tmp_path,
        )  # fmt: skip
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    errors = [line for line in done.stderr.splitlines() if not line.startswith("[")]
    assert len(errors) == 1 and errors[0].startswith("gvdn data: error: ")
    assert OBJPOS in errors[0]
    assert not (dest / OBJPOS).exists() and leftovers(dest) == []


def test_cli_download_unknown_house(tmp_path: Path) -> None:
    done = run_gvdn(
        "data", "download", "--house", "house-III", "--dest", str(tmp_path), home=tmp_path
    )
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1 and "house-III" in done.stderr
