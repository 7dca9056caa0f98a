"""Building the ``gvdn`` parser stays light: the commands' bodies are imported only to run.

Every ``gvdn`` call, ``--help`` and a mistyped flag included, builds the whole parser
(`gvdn.cli.build_parser`); the bodies (``gvdn.cli.<name>_cmd``) import torch, the trainer,
matplotlib or FastAPI at their top, and `gvdn.cli.main` imports the one that runs after parsing.
"""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
from collections.abc import Iterator

import gvdn.benchmark
import gvdn.experiments.config
import gvdn.experiments.demo
import gvdn.experiments.grid
from gvdn.cli import build_parser
from gvdn.cli.parsers import defaults

PROBE = """
import json, sys
CODE
third_party = {m.split(".")[0] for m in sys.modules} - set(sys.stdlib_module_names) - {"gvdn"}
print(json.dumps({"modules": sorted(sys.modules), "third_party": sorted(third_party)}))
"""


def _imported(code: str) -> dict[str, list[str]]:
    out = subprocess.run([sys.executable, "-c", PROBE.replace("CODE", code)], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    return json.loads(out)


def test_building_the_parser_imports_no_torch_plotting_web_nor_trainer() -> None:
    parser = _imported("import gvdn.cli\ngvdn.cli.build_parser()")
    heavy = ("torch", "matplotlib", "fastapi", "uvicorn", "ray", "scipy", "pyarrow")
    assert [m for m in parser["modules"] if m.split(".")[0] in heavy] == []
    assert "gvdn.experiments.training" not in parser["modules"]
    bodies = [m for m in parser["modules"] if m.startswith("gvdn.cli.") and m.endswith("_cmd")]
    assert bodies == []


def test_building_the_parser_imports_no_package_that_import_gvdn_does_not() -> None:
    """``import gvdn`` registers the Gymnasium environments, so gymnasium and numpy come with
    any ``gvdn`` module; the parser adds no third-party package to them but tomli-w, the
    config's writer (pure Python, a millisecond), which `gvdn.experiments.config` imports."""
    package = _imported("import gvdn")
    parser = _imported("import gvdn.cli\ngvdn.cli.build_parser()")
    assert set(parser["third_party"]) - set(package["third_party"]) == {"tomli_w"}


def _parsers(p: argparse.ArgumentParser) -> Iterator[argparse.ArgumentParser]:
    yield p
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                yield from _parsers(child)


def test_every_command_names_a_body_that_exists() -> None:
    """A parser names its body as ``"gvdn.cli.<name>_cmd:function"``; a typo there would only
    show when the command runs."""
    named = [p.get_default("run") for p in _parsers(build_parser())]
    targets = [t for t in named if t is not None]
    assert len(targets) >= 13  # 11 commands, and ``gvdn data``'s two actions
    for target in targets:
        module, _, name = target.partition(":")
        assert module.startswith("gvdn.cli.") and module.endswith("_cmd"), target
        assert callable(getattr(importlib.import_module(module), name)), target


def test_the_parsers_copies_of_defaults_equal_their_owners() -> None:
    """`gvdn.cli.parsers.defaults` copies the four figures whose modules import the trainer or
    torch; every other figure a parser reads it imports from its owner."""
    owners = {
        "DEMO_METHOD": gvdn.experiments.demo.DEMO_METHOD,
        "DEMO_FRAMES": gvdn.experiments.demo.DEMO_FRAMES,
        "SPLIT_SEEDS": gvdn.benchmark.SPLIT_SEEDS,
        "DEFAULT_EPISODES": gvdn.benchmark.DEFAULT_EPISODES,
    }
    assert {name: getattr(defaults, name) for name in owners} == owners
    copied = {n for n in vars(defaults) if n.isupper()}
    assert copied == set(owners)


def test_reading_a_config_imports_no_torch() -> None:
    """The agents' hyper-parameters live apart from their torch code, so the parser (and anyone
    reading a config.toml) reads `ExperimentConfig` and the grid's figures without torch."""
    modules = _imported("import gvdn.experiments.config, gvdn.experiments.grid.spec\n"
                        "import gvdn.agents; gvdn.agents.DQNConfig")["modules"]  # fmt: skip
    assert "torch" not in modules
    assert gvdn.experiments.grid.run_grid is gvdn.experiments.grid.run.run_grid  # loaded on first use
