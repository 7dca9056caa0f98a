"""The package imports, registers its environments and its CLI answers --help."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import gymnasium as gym

import gvdn
from gvdn.envs import ENV_IDS


def test_import_registers_envs() -> None:
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    assert gvdn.__version__


def test_cli_help_lists_every_command() -> None:
    """Each command is registered, and `gvdn --help` names every one in its command list."""
    from gvdn.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    commands = {"houses", "perception", "data", "train", "evaluate", "reproduce", "plot", "demo",
                "bench", "dialog", "operator"}  # fmt: skip
    assert commands <= set(sub.choices)
    out = subprocess.run(
        [sys.executable, "-m", "gvdn", "--help"], capture_output=True, text=True, check=True
    ).stdout
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("    ") and line.split()}
    assert set(sub.choices) <= listed


def test_no_help_text_shows_a_doubled_percent_sign() -> None:
    """argparse %-formats an option's help but not a description: ``95 %%`` in a description
    is printed as it is written (`gvdn evaluate --help` showed "95 %%")."""
    from gvdn.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    texts = {name: child.format_help() for name, child in sub.choices.items()}
    assert [name for name, text in texts.items() if "%%" in text] == []
    assert "95 % Wilson interval" in " ".join(texts["evaluate"].split())


def test_a_negative_seed_flag_is_refused_before_any_work(capsys) -> None:
    """``--seed -5`` used to reach numpy and end in a traceback."""
    import pytest

    from gvdn.cli import main

    for argv in (["demo", "--seed", "-5"], ["dialog", "--interactive", "--seed", "-5"],
                 ["evaluate", "DIR", "--replay-seed", "-1"]):  # fmt: skip
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert "expected a seed" in capsys.readouterr().err


def test_no_module_of_the_package_imports_itself_in_a_circle() -> None:
    """Imports inside functions included: a circle between two modules means one job is split
    between them (report ↔ cross_house once). A package's ``__init__`` re-exporting its
    modules is not a circle of jobs, so edges into a package itself are left out."""
    import ast

    import networkx as nx

    root = Path(__file__).resolve().parents[1] / "gvdn"
    packages = {".".join(p.parent.relative_to(root.parent).parts) for p in root.rglob("__init__.py")}
    graph = nx.DiGraph()
    for path in root.rglob("*.py"):
        module = ".".join(path.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            names += [a.name for a in node.names] if isinstance(node, ast.Import) else []
            for name in names:
                if name.startswith("gvdn") and name not in packages:
                    graph.add_edge(module, name)
    assert list(nx.simple_cycles(graph)) == []


def test_every_usage_line_is_one_line() -> None:
    """argparse's usage lists every option and wraps over several lines; ours fits on one."""
    import argparse

    from gvdn.cli import build_parser

    def parsers(p: argparse.ArgumentParser):  # type: ignore[no-untyped-def]
        yield p
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                for child in action.choices.values():
                    yield from parsers(child)

    seen = 0
    for p in parsers(build_parser()):
        usage = p.format_usage()
        assert usage.strip().count("\n") == 0 and len(usage) < 80, usage
        seen += 1
    assert seen > 12
