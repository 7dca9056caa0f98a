"""The mele labels are a pickle: it must be read without ever running code (docs/design.md §1).

Every way a pickle can call something (GLOBAL, STACK_GLOBAL, INST, EXT*) resolves its callable
through `find_class`; these tests build such pickles, some by hand, and check that loading
them is refused with a one-line `DataError` *and* that their command did not run.
"""

from __future__ import annotations

import collections
import copyreg
import os
import pickle
import pickletools
from collections.abc import Iterator
from pathlib import Path

import pytest

from gvdn.errors import DataError
from gvdn.world import load_house
from gvdn.world.rooms import read_mele_labels, safe_unpickle

from ..conftest import copy_houses_raw

MELE = "mele/scan_to_node_to_room.pkl"


class _Exploit:
    """Unpickling this runs a shell command (the classic pickle attack)."""

    def __init__(self, command: str) -> None:
        self.command = command

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return os.system, (self.command,)


@pytest.fixture
def marker(tmp_path: Path) -> Iterator[Path]:
    """A file the exploit would create; it must never exist."""
    path = tmp_path / "pwned"
    yield path
    assert not path.exists(), "the pickle's command ran"


def command_for(marker: Path) -> str:
    return f"echo hi > {marker}"


def assert_refused(path: Path, name: str = "system") -> None:
    with pytest.raises(DataError) as info:
        safe_unpickle(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert "refused" in message and "names a global" in message and name in message


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_reduce_to_os_system_is_refused_and_not_run(
    tmp_path: Path, marker: Path, protocol: int
) -> None:
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"scan": _Exploit(command_for(marker))}, protocol=protocol))
    assert_refused(path)
    with pytest.raises(DataError):
        read_mele_labels(path, "scan")


def test_inst_opcode_is_refused(tmp_path: Path, marker: Path) -> None:
    """Protocol 0's INST opcode calls module.name(*args) directly."""
    path = tmp_path / "inst.pkl"
    path.write_bytes(b"(S'" + command_for(marker).encode() + b"'\nios\nsystem\n.")
    assert_refused(path)


def test_extension_registry_opcode_is_refused(tmp_path: Path, marker: Path) -> None:
    """EXT1 names a global by a registered code instead of by name: still refused."""
    copyreg.add_extension("os", "system", 240)
    try:
        command = command_for(marker).encode()
        path = tmp_path / "ext.pkl"
        path.write_bytes(
            b"\x80\x02\x82\xf0X" + len(command).to_bytes(4, "little") + command + b"\x85R."
        )
        assert_refused(path)
    finally:
        copyreg.remove_extension("os", "system", 240)


@pytest.mark.parametrize(
    "value", [collections.OrderedDict(a="b"), {1, 2}, Path("x"), pickle.Pickler]
)
def test_any_class_is_refused(tmp_path: Path, value: object) -> None:
    """Not just dangerous callables: any global at all (the file holds only dicts/strings)."""
    path = tmp_path / "class.pkl"
    path.write_bytes(pickle.dumps(value, protocol=2))
    assert_refused(path, name="")


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_plain_containers_round_trip(tmp_path: Path, protocol: int) -> None:
    value = {"scan": {"vp1": "kitchen", "vp2": "no label"}, "all": [1, 2.5, None, True, ("t",)]}
    path = tmp_path / "plain.pkl"
    path.write_bytes(pickle.dumps(value, protocol=protocol))
    assert safe_unpickle(path) == value


@pytest.mark.parametrize("content", [b"", b"\x80\x04\x95", b"not a pickle at all"])
def test_garbage_is_a_one_line_data_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "bad.pkl"
    path.write_bytes(content)
    with pytest.raises(DataError) as info:
        safe_unpickle(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)
    assert "not a readable pickle" in str(info.value)


def test_missing_pickle(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="file not found"):
        safe_unpickle(tmp_path / "nothing.pkl")


def test_real_mele_file_has_no_globals_and_loads(data_dir: Path) -> None:
    raw = (data_dir / MELE).read_bytes()
    opcodes = {op.name for op, _, _ in pickletools.genops(raw)}
    assert not opcodes & {"GLOBAL", "STACK_GLOBAL", "INST", "OBJ", "REDUCE", "EXT1", "EXT2"}
    data = safe_unpickle(data_dir / MELE)
    assert isinstance(data, dict) and "all" in data
    assert len(set(data) - {"all"}) == 10  # the 10 val scans (data README §1)
    assert "8194nk5LbLH" in data and "JF19kD82Mey" not in data  # house-II is a train scan


def test_real_mele_labels_of_house_i(data_dir: Path) -> None:
    labels = read_mele_labels(data_dir / MELE, "8194nk5LbLH")
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in labels.items())
    expected = {"workout/gym/exercise", "hallway", "stairs", "kitchen", "lounge"}
    assert expected <= set(labels.values())
    assert read_mele_labels(data_dir / MELE, "JF19kD82Mey") == {}


def test_loader_refuses_an_evil_mele_file(data_dir: Path, tmp_path: Path, marker: Path) -> None:
    """Even with checksum verification off, the loader only ever uses the safe unpickler."""
    root = copy_houses_raw(data_dir, tmp_path / "raw")
    (root / MELE).write_bytes(pickle.dumps({"8194nk5LbLH": _Exploit(command_for(marker))}))
    with pytest.raises(DataError) as info:
        load_house("house-I", root, verify=False)
    assert str(root / MELE) in str(info.value) and "refused" in str(info.value)
