"""``gvdn policies``: the published policies by name (`gvdn.experiments.published`).

Options: `gvdn.cli.parsers.policies_args`.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

from gvdn.cli.common import print_json
from gvdn.errors import ConfigError
from gvdn.experiments.published import published_policies, results_root


def run(args: argparse.Namespace) -> int:
    """List."""
    root = results_root()
    policies = [p for p in published_policies(root) if not args.filter or args.filter in p.name]
    if not policies:
        what = f" whose name contains {args.filter!r}" if args.filter else ""
        raise ConfigError(f"no published policy{what} under {root}")
    if args.json:
        print_json({"root": str(root), "policies": [dict(asdict(p), run_dir=str(p.run_dir)) for p in policies]})
        return 0
    print(f"{len(policies)} published policies under {root} (gvdn evaluate NAME, gvdn operator --robot NAME):")
    rows = [("name", "method", "condition", "trained on", "seed", "frames", "published SR", "size")]
    for p in policies:
        where = "unseen houses" if p.figure_source == "unseen.json" else "last evaluation"
        rows.append((p.name, p.method, p.condition or "—", _short(p.trained_on), str(p.seed), f"{p.frames:,}",
                     f"{p.figure:.3f} ({where})", f"{p.size / 1024:.0f} KiB"))  # fmt: skip
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip())
    return 0


def _short(houses: str) -> str:
    """A comma-joined house list as its first house and the count of the others."""
    names = houses.split(",")
    return houses if len(names) == 1 else f"{names[0]}+{len(names) - 1}"
