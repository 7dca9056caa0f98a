"""Issue 30, rows 8, 9 and 13: bad arguments and files are one-line errors (exit 2), never
tracebacks; limits are checked before anything is allocated; every read is bounded."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest

from gvdn.cli import main
from gvdn.errors import DataError, GvdnError
from gvdn.experiments.config import MAX_FRAMES, dumps_toml, method_config, read_toml
from gvdn.world.files import read_limited


def _one_line_exit_2(argv: list[str], capsys) -> str:
    """Run the CLI; it must exit 2 with one error line (argparse's usage line aside)."""
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse
        status = exc.code
    assert status == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert err and "Traceback" not in "\n".join(err)
    assert len([line for line in err if not line.startswith(("usage:", " "))]) == 1, err
    return err[-1]


@pytest.mark.parametrize(
    ("argv", "words"),
    [(["train", "--seeds", "1000000000000", "--out", "x"], "at most 1000 seeds"),
     (["train", "--seeds", "0-1000000000000", "--out", "x"], "at most 1000 seeds"),
     (["train", "--n-envs", "1000000000000"], "1 … 1024"),
     (["train", "--eval-episodes", "1000000000000"], "1 … 100000"),
     (["train", "--frames", str(10**30)], f"1 … {MAX_FRAMES}"),
     (["evaluate", "no-run", "--episodes", "1000000000000"], "1 … 100000"),
     (["episodes", "--house", "house-I", "--out", "x", "--n", "1000000000000"], "1 … 1000000"),
     (["reproduce", "--seeds", "1000000000000"], "at most 1000 seeds"),
     (["reproduce", "--workers", "1000000000000"], "1 … 1024"),
     (["bench", "--n-envs", "1000000000000"], "1 … 1024"),
     (["data", "download", "--jobs", "1000000000000"], "1 … 256"),
     (["demo", "--frames", str(10**30)], "1 … 1000000000000"),
     (["dialog", "--train", "--turns", str(10**30)], "1 … 1000000000000")],
)  # fmt: skip
def test_huge_counts_are_refused_before_allocation(argv: list[str], words: str, capsys) -> None:
    assert words in _one_line_exit_2(argv, capsys)


def test_config_a_directory(tmp_path: Path, capsys) -> None:
    line = _one_line_exit_2(["train", "--config", str(tmp_path)], capsys)
    assert str(tmp_path) in line and "directory" in line


def test_config_not_utf8(tmp_path: Path, capsys) -> None:
    path = tmp_path / "c.toml"
    path.write_bytes(b'method = "nav-dqn"\n# \xff\xfe\n')
    line = _one_line_exit_2(["train", "--config", str(path)], capsys)
    assert "c.toml" in line and "UTF-8" in line


def test_config_dev_zero_reads_at_most_the_limit(capsys) -> None:
    line = _one_line_exit_2(["train", "--config", "/dev/zero"], capsys)
    assert "/dev/zero" in line and "1 MiB" in line


def test_a_200_mb_config_is_refused_before_reading_it(tmp_path: Path) -> None:
    path = tmp_path / "big.toml"
    with path.open("wb") as f:
        f.truncate(200 * 1024 * 1024)  # sparse: no disk used
    with pytest.raises(GvdnError, match=r"big\.toml: larger than 1 MiB"):
        read_toml(path)


def test_read_limited_reads_limit_plus_one(tmp_path: Path) -> None:
    path = tmp_path / "f"
    path.write_bytes(b"x" * 11)
    assert read_limited(path, 11) == b"x" * 11
    with pytest.raises(DataError, match="larger than 10 bytes"):
        read_limited(path, 10)


def test_non_utf8_arguments_are_one_line_errors(monkeypatch, capsys) -> None:
    bad = b"\xff\xfe".decode("utf-8", "surrogateescape")  # what Python makes of such argv
    strict = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", errors="strict")
    monkeypatch.setattr(sys, "stderr", strict)
    assert main(["train", "--config", f"/no/such/{bad}.toml"]) == 2
    strict.seek(0)
    text = strict.buffer.getvalue().decode("utf-8")
    assert "no/such" in text and "file not found" in text and len(text.splitlines()) == 1


@pytest.mark.parametrize("where", ["file", "proc"])
def test_out_a_file_or_under_proc(where: str, tmp_path: Path, capsys) -> None:
    out = tmp_path / "a-file" if where == "file" else Path("/proc/gvdn-run")
    if where == "file":
        out.write_text("x")
    line = _one_line_exit_2(["train", "--out", str(out), "--frames", "10", "--eval-every", "10",
                             "--no-progress"], capsys)  # fmt: skip
    assert str(out) in line and "cannot" in line


def test_the_saved_toml_always_reloads() -> None:
    import tomllib

    config = method_config("nav-dqn", frames=MAX_FRAMES, eval_every=MAX_FRAMES)
    assert tomllib.loads(dumps_toml(config))["frames"] == MAX_FRAMES
    with pytest.raises(GvdnError, match=r"frames must be in \[1, "):
        method_config("nav-dqn", frames=10**30)


def test_a_truncated_metrics_csv_of_a_finished_run(tmp_path: Path, capsys) -> None:
    from gvdn.experiments.config import build_config
    from gvdn.experiments.metrics import METRIC_COLUMNS

    run = tmp_path / "run"
    run.mkdir()
    (run / "config.toml").write_text(dumps_toml(build_config(frames=10, eval_every=10)))
    (run / "done").write_text("10\n")
    row = ",".join("1" for _ in METRIC_COLUMNS)
    (run / "metrics.csv").write_text(",".join(METRIC_COLUMNS) + "\n" + row + "\n" + row[:5])
    line = _one_line_exit_2(["train", "--out", str(run), "--frames", "10", "--eval-every", "10",
                             "--no-progress"], capsys)  # fmt: skip
    assert "metrics.csv: line 3 is cut short" in line


def test_a_truncated_vocabulary_json(tmp_path: Path) -> None:
    from gvdn.experiments.runner import _check_vocabulary

    (tmp_path / "vocabulary.json").write_text('{"houses": ["house-I"], "vocab')
    with pytest.raises(DataError, match=r"vocabulary\.json: malformed JSON"):
        _check_vocabulary(tmp_path, '{"houses": ["house-I"], "vocabulary": []}')


def test_no_progress_bar_before_an_argument_error(tmp_path: Path, capsys) -> None:
    line = _one_line_exit_2(["train", "--house", "no-such-house", "--out", str(tmp_path / "r"),
                             "--frames", "10", "--eval-every", "10"], capsys)  # fmt: skip
    assert "no-such-house" in line
    assert not (tmp_path / "r" / "config.toml").exists()  # nothing written for a bad house


def test_the_progress_bar_appears_with_the_first_step(capsys) -> None:
    from gvdn.experiments.config import build_config
    from gvdn.experiments.progress import RunProgress

    with RunProgress(build_config(frames=10, eval_every=10)) as bar:
        assert capsys.readouterr().err == ""
        bar.update(10, {"success_rate": 0.5})
    assert "100%" in capsys.readouterr().err


def test_a_feature_tsv_without_line_ends_stops_at_the_field_limit(tmp_path: Path) -> None:
    from gvdn.world.features import TSV_FIELD_LIMIT, read_resnet_tsv

    path = tmp_path / "features.tsv"
    path.write_bytes(b"x" * (TSV_FIELD_LIMIT + 10))
    with pytest.raises(DataError, match=r"features\.tsv: not a feature TSV"):
        read_resnet_tsv(path, "scan")


@pytest.mark.parametrize("assignment", ["rewards.step=-1e308", "dialog_rewards.success=1e39",
                                        "dqn.lr=1e300"])  # fmt: skip
def test_a_config_value_that_overflows_float32_is_refused(assignment: str, tmp_path: Path,
                                                          capsys) -> None:  # fmt: skip
    """Issue 46, row 4: finite in float64 but ±inf in the float32 networks and buffers."""
    key = assignment.partition("=")[0]
    line = _one_line_exit_2(["train", "--method", "nav-dqn", "--house", "procedural-0",
                             "--frames", "2", "--eval-every", "2", "--n-envs", "2", "--set",
                             assignment, "--no-progress", "--out", str(tmp_path / "r")], capsys)  # fmt: skip
    assert key in line and "float32" in line
    assert not (tmp_path / "r").exists()


BAD_VARIANTS = ["x" * 300, "a|b", "a\nseed = 3", "<script>alert(1)</script>", "../up", "-flag"]


@pytest.mark.parametrize("variant", BAD_VARIANTS)
def test_a_variant_unfit_for_folder_names_and_reports_is_refused(variant: str, tmp_path: Path,
                                                                 capsys) -> None:  # fmt: skip
    """Issue 46, row 13: at the config check, before any directory is made."""
    line = _one_line_exit_2(["train", "--method", "nav-dqn", "--house", "procedural-0",
                             "--frames", "2", "--eval-every", "2", "--n-envs", "2", "--eval-episodes", "1",
                             "--no-progress",
                             "--set", f"variant={variant}", "--out", str(tmp_path / "r")], capsys)  # fmt: skip
    assert "variant must be empty or 1 … 64 letters" in line and len(line) < 300
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("variant", BAD_VARIANTS)
def test_plot_refuses_a_run_whose_config_names_a_bad_variant(variant: str, tmp_path: Path,
                                                             capsys) -> None:  # fmt: skip
    import tomllib

    import tomli_w

    from .experiments.synthetic_runs import LINE_OF_SIGHT, paper_like, write_grid

    grid = write_grid(tmp_path / "grid", paper_like, methods=("nav-dqn",), houses=("house-I",),
                      seeds=(0,), condition=LINE_OF_SIGHT)  # fmt: skip
    config = grid / "nav-dqn__house-I__0" / "config.toml"
    config.write_text(tomli_w.dumps({**tomllib.loads(config.read_text()), "variant": variant}))
    line = _one_line_exit_2(["plot", str(grid), "--out", str(tmp_path / "report")], capsys)
    assert "config.toml: variant must be empty" in line
    assert not (tmp_path / "report" / "RESULTS.md").exists()


@pytest.mark.parametrize(("key", "bound"), [
    ("dqn.buffer_size", 1_000_000), ("dqn.batch_size", 65_536), ("dqn.hidden", 4096),
    ("a2c.hidden", 4096), ("dialog_dqn.buffer_size", 1_000_000), ("task.max_steps", 10_000),
    ("operator.max_turns", 1000), ("operator.max_commands", 100),
])  # fmt: skip
def test_a_size_field_above_its_bound_is_refused_before_allocation(key: str, bound: int,
                                                                   tmp_path: Path, capsys) -> None:  # fmt: skip
    """Issue 46, row 7: a documented upper bound, checked with the config."""
    line = _one_line_exit_2(["train", "--method", "gvdn-d", "--house", "procedural-0",
                             "--frames", "2", "--eval-every", "2", "--n-envs", "2",
                             "--eval-episodes", "1", "--no-progress", "--set", f"{key}={10**12}",
                             "--out", str(tmp_path / "r")], capsys)  # fmt: skip
    assert f"{key} must be in [1, {bound}], got {10**12}" in line


DEEP = "[" * 900 + "]" * 900


@pytest.mark.parametrize("where", ["config", "set"])
def test_a_deeply_nested_toml_value_is_one_line_before_parsing(where: str, tmp_path: Path,
                                                               capsys) -> None:  # fmt: skip
    """Issue 46, row 8: ~900 levels made tomllib's recursion a traceback."""
    if where == "config":
        (tmp_path / "c.toml").write_text(f"x = {DEEP}\n")
        argv = ["train", "--config", str(tmp_path / "c.toml")]
    else:
        argv = ["train", "--set", f"task.targets={DEEP}"]
    assert "nested more than 64 levels deep" in _one_line_exit_2(argv, capsys)


def test_deeply_nested_json_files_are_one_line_errors(tmp_path: Path) -> None:
    """Issue 46, row 8: episode files, operator logs and the small JSON records."""
    from gvdn.dialog.operator_log import read_log
    from gvdn.world.episode_sets import read_episodes
    from gvdn.world.files import SMALL_JSON_LIMIT, read_json

    path = tmp_path / "deep.json"
    path.write_text(DEEP)
    for read in (read_episodes, read_log, lambda p: read_json(p, SMALL_JSON_LIMIT, "record")):
        with pytest.raises(GvdnError, match="nested more than 64 levels deep"):
            read(path)


def test_a_config_with_a_30000_part_dotted_key_is_refused_at_once(tmp_path: Path, capsys) -> None:
    """Issue 46, row 9: tomllib took 30 s on it (quadratic); the limit is checked first."""
    import time

    (tmp_path / "c.toml").write_text("a" + ".a" * 30_000 + " = 1\n")
    start = time.perf_counter()
    line = _one_line_exit_2(["train", "--config", str(tmp_path / "c.toml")], capsys)
    assert "a dotted key of more than 64 parts" in line and time.perf_counter() - start < 5
    (tmp_path / "ok.toml").write_text('method = "nav-dqn"\n' + "[task]\nnoise = 0.1\n")
    assert read_toml(tmp_path / "ok.toml")["task"]["noise"] == 0.1


def _under_address_limit(code: str, gib: int = 3) -> subprocess.CompletedProcess:
    """Run ``code`` in a Python whose address space is capped (``ulimit -v``), for 120 s at most."""
    import os
    import resource

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (gib << 30, gib << 30))

    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          preexec_fn=cap, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})  # fmt: skip


def test_a_bounded_read_allocates_what_it_reads_not_its_limit(tmp_path: Path) -> None:
    """Issue 46, row 6: f.read(8 GiB + 1) reserved 8 GiB first: a MemoryError under ulimit -v."""
    (tmp_path / "small.pt").write_bytes(b"x" * 83_000)
    proc = _under_address_limit(
        "from pathlib import Path; from gvdn.world.files import CHECKPOINT_LIMIT, read_limited\n"
        f"print(len(read_limited(Path({str(tmp_path / 'small.pt')!r}), CHECKPOINT_LIMIT)))")
    assert proc.returncode == 0 and proc.stdout.strip() == "83000", proc.stderr[-500:]


def test_a_feature_tsv_of_dev_zero_is_one_line_in_bounded_memory() -> None:
    """Issue 46, row 5: the line iterator read a whole (endless) line before the field limit."""
    proc = _under_address_limit(
        "from pathlib import Path; from gvdn.errors import DataError\n"
        "from gvdn.world.features import read_resnet_tsv\n"
        "try:\n    read_resnet_tsv(Path('/dev/zero'), 'scan')\n"
        "except DataError as exc:\n    print(exc)")
    assert proc.returncode == 0 and "/dev/zero: a line longer than 2 MiB" in proc.stdout, proc.stderr[-500:]
