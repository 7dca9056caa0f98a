"""The package's exceptions: one flat hierarchy, one-line messages (Gymnasium's `error.py` style).

Every error a user can cause (bad files, unknown names, bad configuration) is a `GvdnError`;
the CLI turns it into a one-line message and exit status 2 (1 for a run that diverged,
`DivergedError`). `check_ranges` is how a config
dataclass checks its fields (docs/agents.md, "Config values are checked").
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Callable
from functools import cache


class GvdnError(Exception):
    """Base class of every error this package raises on bad input."""

    exit_status = 2
    """the CLI's exit status for it"""


class DataError(GvdnError):
    """A data file is missing, malformed or inconsistent."""


class ChecksumError(DataError):
    """A data file's sha256 differs from the manifest."""


class DownloadError(DataError):
    """A file could not be downloaded."""


class UnknownHouseError(GvdnError, KeyError):
    """The house name or scan id is not known."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class UnknownViewpointError(GvdnError, KeyError):
    """A viewpoint id is not in the house."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ConfigError(GvdnError, ValueError):
    """A configuration value or command-line option is invalid."""


class FieldError(ConfigError):
    """A config field's value is out of its range: ``key`` names the field (the dotted path
    once `gvdn.experiments.config.from_dict` has prefixed it, e.g. ``task.noise``)."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(f"{key} {problem}")
        self.key = key
        self.problem = problem


class CheckpointError(DataError):
    """A checkpoint cannot be read, fails its digest, or does not fit the run."""


class DivergedError(GvdnError):
    """A run's weights, losses or rewards became NaN or infinite: training stops (exit 1, not
    bad input), no ``done`` is written and the last finite checkpoint stays."""

    exit_status = 1


class DependencyNotInstalled(GvdnError):
    """An optional dependency (an extra of the package) is not installed."""


class Terminated(BaseException):
    """SIGTERM, raised where a command asked for it (`gvdn.cli.common.sigterm_raises`) so that
    its clean-up runs, as for Ctrl-C; the CLI exits 143, as a shell reports SIGTERM."""


def first_line(exc: BaseException, limit: int = 200) -> str:
    """An exception's message as one short line (its first line, else its type's name)."""
    lines = str(exc).strip().splitlines()
    line = lines[0].strip() if lines else type(exc).__name__
    return line if len(line) <= limit else line[: limit - 1] + "…"


FLOAT32_MAX = 3.4028234663852886e38
"""the largest finite float32 (``numpy.finfo(numpy.float32).max``)"""


def check_ranges(config: object, **rules: str) -> None:
    """Raise `FieldError` for the first field of ``config`` outside its rule.

    A rule is an interval (``"[0, 1]"``, ``"(0, 1]"``), a bound (``">= 1"``, ``"> 0"``) or
    ``"finite"``; the value must be a finite number (a bool is not one) within it. A rule
    starting ``"None or "`` also admits None. A float must also be finite in float32
    (|value| <= `FLOAT32_MAX`), the precision the networks and buffers compute in. Called from the config dataclasses'
    ``__post_init__``, e.g. ``check_ranges(self, noise="[0, 1]", max_steps=">= 1")``.
    """
    for name, rule in rules.items():
        value = getattr(config, name)
        optional = rule.startswith("None or ")
        rule = rule.removeprefix("None or ")
        if value is None and optional:
            continue
        number = isinstance(value, numbers.Real) and not isinstance(value, bool)
        finite = number and (isinstance(value, numbers.Integral) or abs(value) <= FLOAT32_MAX)
        if number and not finite and math.isfinite(value):  # -1e308 would be -inf in float32
            raise FieldError(name, f"must be within float32's range (±{FLOAT32_MAX:.4g}): the "
                             f"networks and buffers hold float32, got {value!r}")  # fmt: skip
        if not (finite and _rule(rule)(value)):
            what = "a finite number" if rule == "finite" else rule
            what = f"in {what}" if rule[0] in "[(" else what
            unset = " (or unset)" if optional else ""
            raise FieldError(name, f"must be {what}{unset}, got {value!r}")


_INTERVAL = re.compile(r"^([\[(])\s*(\S+?)\s*,\s*(\S+?)\s*([\])])$")
_BOUND = re.compile(r"^(>=|>|<=|<)\s*(\S+)$")


@cache
def _rule(rule: str) -> Callable[[float], bool]:
    """The test of a `check_ranges` rule (parsed once)."""
    if rule == "finite":
        return lambda v: True
    if m := _INTERVAL.match(rule):
        lo, a, b, hi = m.group(1), _number(m.group(2)), _number(m.group(3)), m.group(4)
        return lambda v: (a <= v if lo == "[" else a < v) and (v <= b if hi == "]" else v < b)
    if m := _BOUND.match(rule):
        op, a = m.group(1), _number(m.group(2))
        return {">=": lambda v: v >= a, ">": lambda v: v > a,
                "<=": lambda v: v <= a, "<": lambda v: v < a}[op]  # fmt: skip
    raise ValueError(f"not a range rule: {rule!r}")


def _number(text: str) -> float:
    return int(text) if re.fullmatch(r"-?\d+", text) else float(text)
