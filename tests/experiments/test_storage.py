"""Atomic writes under faults: special files are never replaced, a full disk is one line."""

from __future__ import annotations

import errno
import os
import stat
import threading
from pathlib import Path

import pytest

from gvdn.errors import DataError
from gvdn.experiments import storage
from gvdn.experiments.storage import atomic_write_text, save_torch


def test_a_fifo_is_written_to_not_replaced(tmp_path: Path) -> None:
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    atomic_write_text(fifo, "hello\n")
    reader.join(timeout=10)
    assert got == [b"hello\n"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the FIFO, not a regular file
    assert [p.name for p in tmp_path.iterdir()] == ["out.fifo"]  # no temporary left


def test_a_character_device_is_written_to_not_replaced(tmp_path: Path) -> None:
    link = tmp_path / "null"
    link.symlink_to("/dev/null")
    atomic_write_text(link, "x" * 100)
    assert link.is_symlink() and stat.S_ISCHR(os.stat(link).st_mode)


def test_a_directory_is_refused_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(DataError, match="is a directory"):
        atomic_write_text(tmp_path / "d", "x")


def test_a_regular_file_and_a_new_path_are_replaced_atomically(tmp_path: Path) -> None:
    atomic_write_text(tmp_path / "new.txt", "a")
    atomic_write_text(tmp_path / "new.txt", "b")
    assert (tmp_path / "new.txt").read_text() == "b"


def test_a_full_disk_while_writing_a_checkpoint_is_one_line(tmp_path: Path,
                                                            monkeypatch) -> None:  # fmt: skip
    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    (tmp_path / "checkpoint.pt").write_bytes(b"old")
    monkeypatch.setattr(storage.os, "fsync", full)
    with pytest.raises(DataError, match=r"checkpoint\.pt: cannot write .*No space left"):
        save_torch(tmp_path / "checkpoint.pt", {"frames": 1})
    assert (tmp_path / "checkpoint.pt").read_bytes() == b"old"  # the old one stays whole
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"]
