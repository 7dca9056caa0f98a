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
import socket
import subprocess
import sys
import signal
import threading
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from gvdn.errors import ChecksumError, DataError, DownloadError, UnknownHouseError
from gvdn.world import data as data_mod
from gvdn.world import load_house
from gvdn.world.data import cache_dir, download, files_for, manifest_scans, resolve_data_dir
from gvdn.world.files import manifest, sha256_of

from ..conftest import (
    HAVE_ALL_SCANS,
    SHARED_HOUSES,
    SHARED_MATTERPORT,
    copy_houses_raw,
    requires_all_scans,
)

SCAN_I, SCAN_II = "8194nk5LbLH", "JF19kD82Mey"
OBJPOS = "reverie/objpos.json"
CONN_I = f"connectivity/{SCAN_I}_connectivity.json"
SERVER_DEADLINE_S = 120.0
SHARED_FILES = {
    "connectivity/scans.txt",
    "cvdn/house_obj_regions.json",
    "cvdn/house_region_to_panorama.json",
    "matterport_region_classification/test_room_pano_image.txt",
    "matterport_region_classification/test_room_pano_label.txt",
    "matterport_region_classification/train_room_pano_image.txt",
    "matterport_region_classification/train_room_pano_label.txt",
    "mele/scan_to_node_to_room.pkl",
    OBJPOS,
    "sstk-metadata/matterport3d.csv",
}
"""the files every scan shares (the data README's table)"""


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Serves a directory; logs requests; can die midway through chosen files, stall in the
    middle of them, or redirect them to themselves."""

    timeout = 10  # a stuck client cannot hold a handler thread for ever
    truncate: frozenset[str] = frozenset()
    stall: frozenset[str] = frozenset()
    loop: frozenset[str] = frozenset()
    requests: list[str]

    def log_message(self, format: str, *args: Any) -> None:  # quiet
        pass

    def do_GET(self) -> None:
        relative = self.path.lstrip("/")
        self.requests.append(relative)
        if relative in self.truncate:
            self._die_midway(Path(self.directory) / relative)
        elif relative in self.stall:
            self._stall_midway(Path(self.directory) / relative)
        elif relative in self.loop:
            self.send_response(302)
            self.send_header("Location", self.path)
            self.send_header("Content-Length", "0")
            self.end_headers()
        else:
            super().do_GET()

    def _send_half(self, path: Path) -> None:
        """Promise the whole file (Content-Length) and send its first half."""
        body = path.read_bytes()
        self.send_response(200)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body[: len(body) // 2])
        self.wfile.flush()

    def _stall_midway(self, path: Path) -> None:
        """Send half the file, then nothing (the client is killed meanwhile)."""
        self._send_half(path)
        time.sleep(30)

    def _die_midway(self, path: Path) -> None:
        """Send half the file, then close the connection."""
        self._send_half(path)
        self.close_connection = True
        self.connection.shutdown(socket.SHUT_RDWR)


@contextmanager
def serve(
    root: Path,
    truncate: frozenset[str] = frozenset(),
    stall: frozenset[str] = frozenset(),
    loop: frozenset[str] = frozenset(),
) -> Iterator[tuple[str, list[str]]]:
    """(base URL, request log) of a server for `root` on 127.0.0.1; stopped on exit or deadline."""
    requests: list[str] = []
    handler = type("Handler", (_Handler,), {"truncate": truncate, "stall": stall, "loop": loop,
                                            "requests": requests})  # fmt: skip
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


@pytest.fixture(scope="module")
def mirror_dir(data_dir: Path) -> Path:
    """A directory with every file the two paper houses need, to serve as a mirror.

    ``shared/data/houses/raw`` lacks the scans' shared test label lists (which neither
    paper house reads), so it cannot mirror a download; ``shared/data/matterport/raw`` can.
    """
    for root in (data_dir, SHARED_MATTERPORT / "raw"):
        if all((root / f).is_file() for f in files_for([SCAN_I, SCAN_II])):
            return root
    pytest.skip(f"no directory holds all {len(files_for([SCAN_I, SCAN_II]))} paper-house files")


def test_packaged_manifest_equals_the_shared_one() -> None:
    """The packaged manifest is the 90 scans' one, and the paper houses' is a subset of it."""
    packaged = json.loads((Path(data_mod.__file__).parent / "manifest.json").read_text())
    shared = json.loads((SHARED_MATTERPORT / "manifest.json").read_text())
    assert packaged == shared
    assert [(f["file"], f["sha256"], f["url"]) for f in packaged["files"]] == [
        (f["file"], f["sha256"], f["url"]) for f in shared["files"]
    ]
    houses = json.loads((SHARED_HOUSES / "manifest.json").read_text())["files"]
    by_file = {f["file"]: f for f in packaged["files"]}
    assert len(houses) == 79 and all(by_file[f["file"]] == f for f in houses)


def test_manifest_covers_90_scans() -> None:
    entries = manifest()
    assert len(entries) == 10_667
    assert len(manifest_scans()) == 90
    assert SCAN_I in manifest_scans() and SCAN_II in manifest_scans()
    bboxes = [f for f in entries if f.startswith("BBox/")]
    connectivity = [f for f in entries if f.endswith("_connectivity.json")]
    assert (len(bboxes), len(connectivity)) == (10_567, 90)
    assert set(entries) - set(bboxes) - set(connectivity) == SHARED_FILES
    for relative, entry in entries.items():
        assert entry["file"] == f"raw/{relative}"
        assert entry["url"] == (
            f"https://raw.githubusercontent.com/{entry['repository']}/{entry['commit']}/"
            f"{entry['path']}"
        )


def test_manifest_describes_the_raw_files(data_dir: Path) -> None:
    """Every file of the data directory is in the manifest, byte for byte (and with all 90
    scans' data, every manifest file is on disk)."""
    entries = manifest()
    on_disk = {p.relative_to(data_dir).as_posix() for p in data_dir.rglob("*") if p.is_file()}
    assert on_disk <= set(entries)
    assert {f for f in files_for([SCAN_I, SCAN_II]) if f not in SHARED_FILES} <= on_disk
    if HAVE_ALL_SCANS:
        assert on_disk == set(entries)
    for relative in on_disk:
        path, entry = data_dir / relative, entries[relative]
        assert (sha256_of(path), path.stat().st_size) == (entry["sha256"], entry["bytes"])


def test_files_for_a_house() -> None:
    files = files_for([SCAN_I])
    assert CONN_I in files
    assert sum(f.startswith(f"BBox/{SCAN_I}_") for f in files) == 20
    assert not any(SCAN_II in f for f in files)
    assert set(files) == SHARED_FILES | {CONN_I} | {f for f in files if f.startswith("BBox/")}
    assert files_for(None) == sorted(manifest())
    assert len(files_for([SCAN_I, SCAN_II])) == 2 + 20 + 50 + len(SHARED_FILES)


def test_files_for_an_unknown_scan_names_it() -> None:
    with pytest.raises(UnknownHouseError) as info:
        files_for([SCAN_I, "ZZZZZZZZZZZ"])
    message = str(info.value)
    assert "\n" not in message and "'ZZZZZZZZZZZ'" in message and "90" in message
    assert SCAN_I not in message


# Downloads --------------------------------------------------------------------------------


@pytest.mark.parametrize("jobs", [1, 4])
def test_good_server_gives_identical_verified_files(
    mirror_dir: Path, tmp_path: Path, house_i: Any, house_ii: Any, jobs: int
) -> None:
    dest = tmp_path / "dest"
    wanted = files_for([SCAN_I, SCAN_II])
    with serve(mirror_dir) as (url, requests):
        paths = download([SCAN_I, SCAN_II], dest, mirror=url, jobs=jobs)
    assert sorted(requests) == wanted
    assert [p.relative_to(dest).as_posix() for p in paths] == wanted
    for relative in wanted:
        assert (dest / relative).read_bytes() == (mirror_dir / relative).read_bytes(), relative
    assert_nothing_corrupt(dest)
    assert load_house("house-I", dest) == house_i
    assert load_house("house-II", dest) == house_ii


def test_rerun_after_a_good_download_fetches_nothing(mirror_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    calls: list[str] = []
    with serve(mirror_dir) as (url, requests):
        first = download([SCAN_I], dest, mirror=url)
        fetched = len(requests)
        again = download([SCAN_I], dest, mirror=url, progress=lambda r, i, n: calls.append(r))
        assert len(requests) == fetched == len(files_for([SCAN_I]))
    assert again == first
    assert calls == files_for([SCAN_I])  # progress still reports every file


def test_wrong_digest_keeps_nothing(mirror_dir: Path, tmp_path: Path) -> None:
    served = copy_houses_raw(mirror_dir, tmp_path / "served")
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
    mirror_dir: Path, tmp_path: Path, house_i: Any
) -> None:
    dest = tmp_path / "dest"
    with serve(mirror_dir, truncate=frozenset({OBJPOS})) as (url, _):
        with pytest.raises(DownloadError) as info:
            download([SCAN_I], dest, mirror=url)
    assert "\n" not in str(info.value) and OBJPOS in str(info.value)
    assert not (dest / OBJPOS).exists()
    assert_nothing_corrupt(dest)
    with pytest.raises(DataError, match="file not found"):  # the partial set is never used
        load_house("house-I", dest)

    with serve(mirror_dir) as (url, requests):  # a later good run completes only what is missing
        download([SCAN_I], dest, mirror=url)
    missing = [f for f in files_for([SCAN_I]) if f >= OBJPOS]  # files are fetched in order
    assert sorted(requests) == missing
    assert load_house("house-I", dest) == house_i


def test_missing_file_on_server_is_a_download_error(mirror_dir: Path, tmp_path: Path) -> None:
    served = copy_houses_raw(mirror_dir, tmp_path / "served")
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
    assert not (tmp_path / "dest").exists()  # no empty data directory, no empty BBox/


def test_a_failed_download_leaves_no_empty_folder(mirror_dir: Path, tmp_path: Path) -> None:
    """Files fetched before the failure stay (a rerun skips them); the folders it made and
    left empty go; nothing that was there before goes."""
    served = copy_houses_raw(mirror_dir, tmp_path / "served")
    (served / CONN_I).unlink()  # 404 after every BBox/ file (the files come in sorted order)
    dest = tmp_path / "cache" / "gvdn" / "houses"
    with serve(served) as (url, _), pytest.raises(DownloadError):
        download([SCAN_I], dest, mirror=url)
    assert not (dest / "connectivity").exists() and any((dest / "BBox").iterdir())
    assert leftovers(dest) == [] and all(any(p.iterdir()) for p in dest.rglob("*") if p.is_dir())
    for box in (served / "BBox").glob(f"{SCAN_I}_*.json"):
        box.unlink()  # now the first file fails: not even the data directory stays
    fresh = tmp_path / "other" / "gvdn" / "houses"
    (tmp_path / "other" / "mine").mkdir(parents=True)  # another program's, empty: kept
    with serve(served) as (url, _), pytest.raises(DownloadError):
        download([SCAN_I], fresh, mirror=url)
    assert not (tmp_path / "other" / "gvdn").exists() and (tmp_path / "other" / "mine").is_dir()


def test_a_redirect_loop_is_a_one_line_download_error(mirror_dir: Path, tmp_path: Path) -> None:
    with serve(mirror_dir, loop=frozenset({CONN_I})) as (url, _):
        with pytest.raises(DownloadError) as info:
            download([SCAN_I], tmp_path / "dest", mirror=url)
    message = str(info.value)
    assert "\n" not in message and CONN_I in message and "redirect loop" in message
    assert leftovers(tmp_path / "dest") == []


def test_a_killed_download_leaves_part_files_that_the_next_one_removes(
    mirror_dir: Path, tmp_path: Path
) -> None:
    dest = tmp_path / "dest"
    with serve(mirror_dir, stall=frozenset({OBJPOS})) as (url, _):
        env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
        proc = subprocess.Popen(
            [sys.executable, "-m", "gvdn", "data", "download", "--mirror", url, "--dest",
             str(dest), "--house", "house-I", "--jobs", "1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )  # fmt: skip
        stalled = (dest / OBJPOS).parent
        try:
            deadline = time.monotonic() + 60
            while not list(stalled.glob(".objpos.json.*.part")) and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
    (part,) = leftovers(dest)  # what kill -9 leaves: the file it was writing
    assert part.parent == stalled and not (dest / OBJPOS).exists()
    with serve(mirror_dir) as (url, _):
        download([SCAN_I], dest, mirror=url)
    assert_nothing_corrupt(dest)


def test_a_running_downloads_part_files_are_left_alone(mirror_dir: Path, tmp_path: Path) -> None:
    import fcntl

    dest = tmp_path / "dest"
    live = dest / "reverie" / ".objpos.json.abc123.part"
    live.parent.mkdir(parents=True)
    live.write_bytes(b"half")
    fd = os.open(dest, os.O_RDONLY)  # what a running download holds: a shared lock on dest
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)
        with serve(mirror_dir) as (url, _):
            download([SCAN_I], dest, mirror=url)
        assert live.exists()
    finally:
        os.close(fd)
    live.unlink()
    assert_nothing_corrupt(dest)


def test_a_corrupt_local_file_is_replaced(mirror_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    with serve(mirror_dir) as (url, requests):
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
    mirror_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("GVDN_DATA_DIR", raising=False)
    with serve(mirror_dir) as (url, _):
        download([SCAN_II], mirror=url)
    assert load_house("house-II").n_viewpoints == 50  # found through the cache


# The CLI ----------------------------------------------------------------------------------


def run_gvdn(*args: str, home: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "GVDN_DATA_DIR"}
    env["XDG_CACHE_HOME"] = str(home / "cache")  # never the user's real cache
    return subprocess.run(
        [sys.executable, "-m", "gvdn", *args], capture_output=True, text=True, env=env, timeout=120
    )


def test_cli_download_then_houses(mirror_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    with serve(mirror_dir) as (url, requests):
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


@pytest.mark.parametrize("how", ["truncate", "loop"])
def test_cli_download_failure_is_one_error_line(mirror_dir: Path, tmp_path: Path, how: str) -> None:
    dest = tmp_path / "dest"
    with serve(mirror_dir, **{how: frozenset({OBJPOS})}) as (url, _):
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


@pytest.mark.parametrize("name", ["house-III", "ZZZZZZZZZZZ"])
def test_cli_download_unknown_house(tmp_path: Path, name: str) -> None:
    done = run_gvdn("data", "download", "--house", name, "--dest", str(tmp_path), home=tmp_path)
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1 and name in done.stderr
    assert not (tmp_path / "connectivity").exists()  # nothing fetched before the check


def test_cli_download_default_is_the_two_paper_houses(mirror_dir: Path, tmp_path: Path) -> None:
    dest = tmp_path / "dest"
    with serve(mirror_dir) as (url, requests):
        done = run_gvdn("data", "download", "--mirror", url, "--dest", str(dest), home=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(requests) == files_for([SCAN_I, SCAN_II])


def test_cli_download_a_scan_by_id(mirror_dir: Path, tmp_path: Path) -> None:
    """--house takes any of the 90 scan ids (here house-II's, as the fallback data holds it)."""
    dest = tmp_path / "dest"
    with serve(mirror_dir) as (url, requests):
        done = run_gvdn(
            "data", "download", "--mirror", url, "--dest", str(dest), "--house", SCAN_II,
            "--jobs", "3", home=tmp_path,
        )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert sorted(requests) == files_for([SCAN_II])
    assert_nothing_corrupt(dest)


@requires_all_scans
def test_cli_download_all_covers_every_file_of_the_90_scans(
    data_dir: Path, tmp_path: Path
) -> None:
    """`--all` checks all 10,667 files and fetches exactly the missing and corrupt ones.

    The destination starts with every file but one scan's, two shared ones and a corrupt
    one present (as links to the real files), so the test stays fast; a full download from
    a local mirror takes ~17 s (docs/data.md).
    """
    dest = tmp_path / "dest"
    scan, other = "x8F5xyUWy9e", "zsNo4HB9uLZ"
    absent = {f for f in files_for([scan]) if f not in SHARED_FILES} | {
        OBJPOS,
        "matterport_region_classification/test_room_pano_label.txt",
    }
    corrupt = f"connectivity/{other}_connectivity.json"
    for relative in manifest():
        if relative not in absent | {corrupt}:
            (dest / relative).parent.mkdir(parents=True, exist_ok=True)
            (dest / relative).symlink_to(data_dir / relative)
    (dest / corrupt).write_text("[]")
    with serve(data_dir) as (url, requests):
        done = run_gvdn(
            "data", "download", "--all", "--mirror", url, "--dest", str(dest), home=tmp_path
        )
    assert done.returncode == 0, done.stderr[-2000:]
    assert sorted(requests) == sorted(absent | {corrupt})
    assert f"{len(manifest())} files verified in {dest}" in done.stdout
    assert len([line for line in done.stderr.splitlines() if line.startswith("[")]) == 10_667
    assert_nothing_corrupt(dest)
    assert {p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_file()} == set(
        manifest()
    )


def test_cli_download_all_and_house_are_exclusive(tmp_path: Path) -> None:
    done = run_gvdn("data", "download", "--all", "--house", "house-I", home=tmp_path)
    assert done.returncode == 2 and "not allowed with" in done.stderr
