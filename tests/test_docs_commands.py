"""Every fenced shell block of README.md and docs/*.md runs as written on a fresh clone.

Each document's blocks run in order in a fresh "clone" (a temporary directory with the
checkout's package, configs, benchmarks, examples and docs linked in, so that what the
commands write lands there), through `.venv/bin/gvdn` and `.venv/bin/python` wrappers for this
interpreter. A command runs as written unless this file's tables say otherwise:

* `SHORTEN`: long commands (training, a grid, a benchmark) run with a shortened budget, each
  rule a regex and the flags it substitutes;
* `SKIP`: commands that cannot run here, each with the reason (the internet, a Ray cluster,
  installing packages, a person at the keyboard, writing into the committed results);
* `SERVE`: servers, which must start and print their URL within `SERVE_SECONDS`, then stop.

Every ``` block must name its language, so that no shell block escapes: ``bash``/``sh`` blocks
run, ``text`` blocks are output, ``python`` blocks are code (the Stable-Baselines3 snippet of
docs/benchmark.md runs too, with 2,000 frames, when Stable-Baselines3 is installed). Nothing
under the checkout may change (checked with git).
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from .conftest import DATA_DIR, HAVE_ALL_SCANS, HAVE_DATA

REPO = Path(__file__).resolve().parents[1]
DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SHELL = ("bash", "sh", "shell")
BLOCK = re.compile(r"^```(?P<lang>[\w-]*)[^\n]*\n(?P<body>.*?)^```", re.S | re.M)
TIMEOUT_S = 240
SERVE_SECONDS = 20

TRAIN_BUDGET = "--frames 2000 --eval-every 1000 --eval-episodes 5 --no-progress"
GRID_BUDGET = "--frames 1000 --eval-every 500 --eval-episodes 5 --no-progress"


def _drop(flag: str, cmd: str) -> str:
    """``cmd`` without ``flag`` and its value."""
    return re.sub(rf"\s{re.escape(flag)}(\s+[^\s-][^\s]*)?(?=\s|$)", "", cmd)


def _train(cmd: str) -> str:
    cmd = re.sub(r"--seeds 0-9\b", "--seeds 0-1", _drop("--frames", cmd))
    return f"{cmd} {TRAIN_BUDGET}"


def _grid(cmd: str) -> str:
    cmd = _drop("--frames", cmd)
    cmd = re.sub(r"--seeds (\d+)(?=\s|$)", "--seeds 1", cmd)
    if "--methods" not in cmd:
        cmd += " --methods nav-rbd-dqn"  # one method that talks: its dialogs reach the report
    if "--houses" not in cmd:
        cmd += " --houses house-I"
    return f"{cmd} {GRID_BUDGET}"


def _sub(pattern: str, replacement: str) -> Callable[[str], str]:
    return lambda cmd: re.sub(pattern, replacement, cmd)


SHORTEN: list[tuple[str, Callable[[str], str]]] = [
    (r"\bgvdn train\b", _train),
    (r"\bgvdn reproduce --experiment configs/cross-house-r2r", lambda c: c + " --quick --no-progress"),
    (r"\bgvdn reproduce\b(?!.*--backend ray)", _grid),
    (r"\bgvdn bench --train\b", lambda c: _drop("--frames", c.replace("--seeds 10", "--seeds 2"))
     + " --frames 1000 --methods nav-dqn gvdn-d"),
    (r"\bgvdn bench\b(?! --train)", lambda c: c + " --seconds 0.05 --n-envs 1 64"),
    (r"\bgvdn dialog --train\b", lambda c: _drop("--probe-every", _drop("--turns", c)) + " --turns 600 --probe-every 300"),
    (r"\bgvdn demo\b(?!.*--run)", lambda c: c + " --frames 2000"),
    (r"benchmarks/bench_env_step\.py", lambda c: c + " --seconds 0.05 --n-envs 1 64"),
    (r"benchmarks/bench_perception\.py", lambda c: _drop("--repeat", c) + " --repeat 1"),
    (r"benchmarks/bench_vector_env\.py", lambda c: re.sub(r"--num-envs [\d ]+", "--num-envs 64 ",
     _drop("--seconds", _drop("--rounds", c))) + " --rounds 1 --seconds 0.2"),
    (r"benchmarks/bench_two_trainers\.py", lambda c: c + " --frames 1000"),
    (r"benchmarks/operator_load\.py", lambda c: _drop("--sessions", c) + " --sessions 3"),
    (r"benchmarks/operator_fuzz\.py", lambda c: c + " --body-mb 4"),
    (r"benchmarks/operator_study\.py", _sub(r"--out docs/results/person-dialog --episodes 500 --page-episodes 20",
     "--out operator-study --episodes 20 --page-episodes 1")),
    (r"benchmarks/bench_sb3_dqn\.py", lambda c: _drop("--frames", c) + " --frames 1000"),
    (r"benchmarks/policy_benchmark\.py", _sub(r"docs/results/policies --out \S+",
     "docs/results/policies/runs/line-of-sight_scene --split val --out benchmark_val.json")),
    (r"examples/ppo_vector\.py", lambda c: c + " --total-timesteps 1024 --num-envs 8 --num-steps 32"
     " --eval-episodes 8 --eval-every 1"),
    (r"^make (test|reproduce)\b", _sub(r"^make ", "make -n ")),  # the Makefile parses; make test runs this suite
]
"""(regex of a command, how it is shortened): training and grids with a budget of a few thousand
frames, benchmarks with a fraction of a second per figure"""

SKIP: list[tuple[str, str]] = [
    (r"\bpip install\b|python3 -m venv", "installs packages: the tests run in an installed environment"),
    (r"\bgvdn data download\b", "fetches the data from GitHub: no internet in the tests (tests/world/test_download.py runs it against a local mirror)"),
    (r"^ray start\b|--backend ray", "needs a Ray cluster (tests/experiments/test_grid.py runs the Ray backend locally when ray is installed)"),
    (r"^git worktree add\b", "makes a git worktree of another commit beside the clone (a recipe for comparing two trees)"),
    (r"benchmarks/bench_side_by_side\.py", "compares two source trees: needs the worktree of the line before"),
    (r"bench_two_trainers\.py --method gvdn-a", "the script of the line before, for another method: it runs once"),
    (r"operator_load\.py --sessions 200", "the script of the line before with more sessions: it runs once"),
    (r"benchmarks/rescore_unseen\.py docs/results/cross-house\b", "re-scores the 18 published 8-house runs on 1,100 episodes each, minutes of work (tests/experiments/test_cross_house.py scores runs on unseen houses)"),
    (r"--experiment cross-house", "trains on 8 scans and tests on 4 others; tests/experiments/test_cross_house.py runs it with --quick"),
    (r"\bgvdn plot docs/results\b|--publish docs/results", "rewrites the committed results tree (tests/experiments/test_results_evidence.py does this on a copy)"),
    (r"--operator-log\b", "replays a log of people playing the operator, which only `gvdn operator` and people make (tests/web covers the replay)"),
    (r"--robot terminal\b", "waits for a person at the terminal to play the robot (tests/web/test_cli.py plays it through a pipe)"),
]
"""(regex of a command, why it cannot run here)"""

SERVE = r"\bgvdn operator\b"
"""servers: started with --port 0, they must print their URL, then are stopped"""

NEEDS_ALL_SCANS = r"\bgvdn houses --all\b|benchmarks/bench_all_scans\.py|HxpKQynjfin|runs/two\b"
"""commands over scans other than the two paper houses: skipped when only those are present"""


PLACEHOLDER = r"\[--|\b(DIR|FILE|URL|RUN_DIR|TREE|OLD_\w+|NEW_\w+|HEAD_IP|VIEWPOINT|CATEGORY)\b|\.\.\."
"""what stands for a value in a command, where the docs must give one"""


def shell_blocks(path: Path) -> list[tuple[int, str]]:
    """(line, text) of each shell block of a document."""
    text = path.read_text(encoding="utf-8")
    return [(text[: m.start()].count("\n") + 1, m["body"]) for m in BLOCK.finditer(text) if m["lang"] in SHELL]


def commands(block: str) -> list[str]:
    """The block's commands: continuation lines joined, comments and blank lines left out."""
    out = []
    for line in block.replace("\\\n", " ").splitlines():
        code = line.split(" #", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if code:
            out.append(" ".join(code.split()))
    return out


def plan(cmd: str) -> tuple[str, str]:
    """(``run`` | ``serve`` | ``skip``, the command to run or the reason to skip)."""
    for pattern, reason in SKIP:
        if re.search(pattern, cmd):
            return "skip", reason
    if re.search(NEEDS_ALL_SCANS, cmd) and not HAVE_ALL_SCANS:
        return "skip", f"needs all 90 scans (gvdn data download --all); {DATA_DIR} holds the two paper houses"
    if "bench_sb3" in cmd and importlib.util.find_spec("stable_baselines3") is None:
        return "skip", "needs stable-baselines3, which the line before installs (not a dependency of gvdn)"
    if re.search(SERVE, cmd):
        return "serve", f"{cmd} --port 0"
    for pattern, shorten in SHORTEN:
        if re.search(pattern, cmd):
            return "run", shorten(cmd)
    return "run", cmd


def _clone(root: Path) -> Path:
    """A fresh-clone stand-in: the checkout's files linked in, its own .venv/bin wrappers."""
    clone = root / "clone"
    clone.mkdir()
    for name in ("gvdn", "configs", "benchmarks", "examples", "docs", "tests", "Makefile", "pyproject.toml"):
        (clone / name).symlink_to(REPO / name)
    bin_dir = clone / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    for name, args in (("gvdn", '-m gvdn "$@"'), ("python", '"$@"'), ("python3", '"$@"')):
        (bin_dir / name).write_text(f'#!/bin/sh\nexec "{sys.executable}" {args}\n')
        (bin_dir / name).chmod(0o755)
    return clone


def _environment(root: Path, clone: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{clone / '.venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = f"{REPO}{os.pathsep}{env['PYTHONPATH']}" if env.get("PYTHONPATH") else str(REPO)
    env["GVDN_DATA_DIR"] = str(DATA_DIR)
    env["XDG_DATA_HOME"] = str(root / "xdg-data")  # the operator's log, say
    env["MPLBACKEND"] = "Agg"
    return env


def _git_status() -> str | None:
    if not (REPO / ".git").exists() or shutil.which("git") is None:
        return None
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=REPO,
                          capture_output=True, text=True, check=True).stdout  # fmt: skip


def _serve(cmd: str, clone: Path, env: dict[str, str], log: Path) -> str:
    """Start a server, wait for its URL, stop it; the failure, or ``""``."""
    with log.open("w") as out:
        proc = subprocess.Popen(["bash", "-c", f"exec {cmd}"], cwd=clone, env=env, stdin=subprocess.DEVNULL,
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
        deadline = time.monotonic() + SERVE_SECONDS
        while time.monotonic() < deadline and proc.poll() is None and "http://" not in log.read_text():
            time.sleep(0.2)
        alive = proc.poll() is None
        if alive:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    seen = log.read_text()
    if "http://" not in seen:
        return f"no URL within {SERVE_SECONDS} s (alive: {alive}): {seen[-800:]}"
    return ""


def _in_process(cmd: str, clone: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str] | None:
    """A plain ``gvdn ...`` command (no pipes or redirections) through `gvdn.cli.main` in this
    process, in the clone with its environment: a new interpreter per command would spend most
    of this test importing torch. None for any other command (it goes to bash)."""
    words = cmd.split(maxsplit=1)
    if not words or words[0] not in ("gvdn", ".venv/bin/gvdn") or re.search(r"[|<>;&`]", cmd):
        return None
    import contextlib
    import io

    from gvdn.cli import main

    argv = shlex.split(_expand(cmd, env))[1:]
    out, err = io.StringIO(), io.StringIO()
    saved_env, saved_cwd = dict(os.environ), os.getcwd()
    try:
        os.environ.clear()
        os.environ.update(env)
        os.chdir(clone)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's errors and --help
                code = exc.code if isinstance(exc.code, int) else 1
    finally:
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())


def _expand(cmd: str, env: dict[str, str]) -> str:
    return re.sub(r"\$(\w+)|\$\{(\w+)\}", lambda m: env.get(m[1] or m[2], ""), cmd)


def run_document(path: Path, root: Path) -> tuple[list[str], list[str]]:
    """Run a document's shell blocks in order; (failures, skipped with reasons)."""
    clone = _clone(root)
    env = _environment(root, clone)
    failures, skipped = [], []
    for line, block in shell_blocks(path):
        for cmd in commands(block):
            where = f"{path.relative_to(REPO)}:{line}: {cmd}"
            if (m := re.fullmatch(r"([A-Z_][A-Z0-9_]*)=(\S+)", cmd)) is not None:
                env[m[1]] = m[2]  # a variable the next lines use
                continue
            kind, what = plan(cmd)
            if kind == "skip":
                skipped.append(f"{where}  [skipped: {what}]")
                continue
            if kind == "serve":
                problem = _serve(what, clone, env, root / "server.log")
                if problem:
                    failures.append(f"{where}\n  ran: {what}\n  {problem}")
                continue
            start = time.perf_counter()
            proc = _in_process(what, clone, env) or subprocess.run(
                ["bash", "-c", f"set -euo pipefail; {what}"], cwd=clone, env=env, stdin=subprocess.DEVNULL,
                capture_output=True, text=True, timeout=TIMEOUT_S)  # fmt: skip
            skipped.append(f"{where}  [{time.perf_counter() - start:.1f} s]")
            if os.environ.get("GVDN_DOCS_TRACE"):
                print(where, proc.returncode, f"{time.perf_counter() - start:.1f} s", flush=True)
            if proc.returncode != 0:
                tail = (proc.stderr or proc.stdout)[-1500:]
                failures.append(f"{where}\n  ran: {what}\n  exit {proc.returncode}: {tail}")
    return failures, skipped


@pytest.mark.skipif(not HAVE_DATA, reason=f"house data not found at {DATA_DIR}")
@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_shell_block_runs_as_written(path: Path, tmp_path: Path) -> None:
    before = _git_status()
    failures, skipped = run_document(path, tmp_path)
    print("\n".join(skipped))  # the skipped commands, each with its reason (pytest -s shows them)
    assert not failures, "\n\n".join(failures)
    assert _git_status() == before, "a documented command changed the checkout"


def test_every_code_block_names_its_language() -> None:
    """An untagged block could hide a shell command from the test above."""
    for path in DOCUMENTS:
        text = path.read_text(encoding="utf-8")
        for m in BLOCK.finditer(text):
            line = text[: m.start()].count("\n") + 1
            assert m["lang"], f"{path.relative_to(REPO)}:{line}: a ``` block without a language"


def test_every_skip_and_shortening_rule_matches_a_documented_command() -> None:
    """The tables stay honest: no rule for a command the docs no longer have."""
    documented = [c for p in DOCUMENTS for _, b in shell_blocks(p) for c in commands(b)]
    for pattern, _ in [*SKIP, *SHORTEN]:
        assert any(re.search(pattern, c) for c in documented), pattern
    assert all(reason for _, reason in SKIP)


def test_no_command_points_outside_the_clone_or_at_a_placeholder() -> None:
    """A fresh clone has no ../shared beside it, and `[--json]` or `DIR` is not a command."""
    for path in DOCUMENTS:
        for line, block in shell_blocks(path):
            for cmd in commands(block):
                if plan(cmd)[0] == "skip":
                    continue
                assert "../shared" not in cmd, f"{path.name}:{line}: {cmd}"
                assert not re.search(PLACEHOLDER, cmd), f"{path.name}:{line}: {cmd}"


@pytest.mark.skipif(not HAVE_DATA, reason=f"house data not found at {DATA_DIR}")
def test_the_stable_baselines3_snippet_runs_with_one_thread(tmp_path: Path) -> None:
    """docs/benchmark.md's snippet, 2,000 frames instead of 200,000 (item 7: it used to take
    every thread and run for minutes with no expected result)."""
    text = (REPO / "docs" / "benchmark.md").read_text(encoding="utf-8")
    [snippet] = [m["body"] for m in BLOCK.finditer(text) if m["lang"] == "python" and "stable_baselines3" in m["body"]]
    assert "torch.set_num_threads(1)" in snippet and "seed=0" in snippet
    assert "{'mean': 0.55" in text  # what it prints, said beside it
    pytest.importorskip("stable_baselines3")
    script = tmp_path / "snippet.py"
    script.write_text(snippet.replace(".learn(200_000)", ".learn(2_000)"))
    env = {**os.environ, "GVDN_DATA_DIR": str(DATA_DIR), "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-1500:]
    assert proc.stdout.startswith("{'mean': ")


def test_shlex_can_read_every_command() -> None:
    """Quotes are balanced: what the docs show is one command a shell can parse."""
    for path in DOCUMENTS:
        for line, block in shell_blocks(path):
            for cmd in commands(block):
                shlex.split(cmd)
