"""The package's file names say one thing each (issue 31, docs/design.md "Where each rule lives").

A newcomer who searches for ``operator.py`` must find one module: two files of one name in
different folders (the CLI's ``parsers/operator.py`` beside ``dialog/operator.py``, as once)
make every traceback and every grep ambiguous.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import gvdn

PACKAGE = Path(gvdn.__file__).resolve().parent


def test_no_two_modules_share_a_file_name() -> None:
    by_name: dict[str, list[str]] = defaultdict(list)
    for path in PACKAGE.rglob("*.py"):
        if path.name not in ("__init__.py", "__main__.py"):
            by_name[path.name].append(str(path.relative_to(PACKAGE)))
    shared = {name: paths for name, paths in by_name.items() if len(paths) > 1}
    assert not shared, f"module file names used more than once: {shared}"


BELOW_REPORTING = ("agents", "benchmark", "dialog", "envs", "experiments", "web", "world")
"""the packages the reporting layer sits above (docs/design.md §16): none of them imports it"""


def test_nothing_below_the_reporting_layer_imports_it() -> None:
    import ast

    upward = []
    for name in BELOW_REPORTING:
        for path in (PACKAGE / name).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                modules = [node.module or ""] if isinstance(node, ast.ImportFrom) else []
                modules += [a.name for a in node.names] if isinstance(node, ast.Import) else []
                upward += [f"{path.relative_to(PACKAGE)}: {m}" for m in modules
                           if m == "gvdn.reporting" or m.startswith("gvdn.reporting.")]  # fmt: skip
    assert not upward, f"imports of gvdn.reporting below it: {upward}"
