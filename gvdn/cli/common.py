"""Options and helpers shared by several commands.

The parsers (`gvdn.cli.parsers`) import this module, so it stays light: argparse, the json and
math modules and the light `gvdn.world.loaders`, `gvdn.dialog.operator` and
`gvdn.experiments.config` (which the parsers read their defaults from anyway), nothing that
imports torch or the training code (tests/test_cli_imports.py).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import sys
import threading
import tomllib
from collections.abc import Callable, Iterator
from typing import Any

from gvdn.dialog.operator import MODES, PERSON, PERSON_NOISE
from gvdn.errors import DataError, Terminated
from gvdn.experiments.config import merge
from gvdn.world.files import MAX_KEY_PARTS, parse_toml
from gvdn.world.loaders import HOUSE_SCANS


def add_data_dir(parser: argparse.ArgumentParser) -> None:
    """``--data-dir``: where the house files are (default $GVDN_DATA_DIR, then the cache)."""
    parser.add_argument(
        "--data-dir",
        metavar="DIR",
        help="data directory laid out like shared/data/houses/raw "
        "(default: $GVDN_DATA_DIR, then the user cache)",
    )


def add_houses(parser: argparse.ArgumentParser, default: list[str] | None = None) -> None:
    """``--house NAME`` (repeatable): house-I, house-II or a scan id."""
    parser.add_argument(
        "--house",
        dest="houses",
        action="append",
        metavar="NAME",
        help=f"house name or scan id, repeatable (default: {', '.join(default or list(HOUSE_SCANS))})",
    )
    parser.set_defaults(default_houses=default or list(HOUSE_SCANS))


def houses_of(args: argparse.Namespace) -> list[str]:
    """The houses a command should act on."""
    return args.houses or args.default_houses


def add_perception(parser: argparse.ArgumentParser, what: str = "features and dialogs") -> None:
    """``--perception NAME``: line-of-sight or annotated (checked by the command: an unknown
    name is a one-line error, exit status 2)."""
    parser.add_argument(
        "--perception",
        metavar="NAME",
        help=f"what the robot sees ({what}): line-of-sight (default: annotated boxes plus "
        "the named objects in view, range and line of sight permitting) or annotated "
        "(REVERIE's boxes only)",
    )


def print_json(data: Any) -> None:
    """Print one JSON document; NaN and ±inf (no JSON values) are printed as null."""
    json.dump(json_safe(data), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def json_safe(data: Any) -> Any:
    """``data`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: json_safe(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [json_safe(v) for v in data]
    return data


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """SIGTERM raises `Terminated` while the block runs, so that its ``except``/``finally``
    clean-up runs (Python's default is to die at once, leaving what a start had written)."""
    if threading.current_thread() is not threading.main_thread():  # signals go to the main one
        yield
        return

    def raise_terminated(signum: int, frame: object) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _whole_number(text: str) -> int:
    """An argparse type's first step: the text as an int, or argparse's one-line error."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    value = _whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def int_in(low: int, high: int) -> Callable[[str], int]:
    """argparse type: a whole number ``low`` … ``high``, checked before anything is allocated
    for it (the bound is in the message)."""

    def parse(text: str) -> int:
        value = _whole_number(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number {low} … {high}, got {value}")
        return value

    return parse


def seconds(upper: float, *, positive: bool = False) -> Callable[[str], float]:
    """argparse type: a finite number of seconds, >= 0 (> 0 if ``positive``) and <= ``upper``
    (NaN and inf would make every comparison with a deadline false)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
        low = value > 0 if positive else value >= 0
        if not (math.isfinite(value) and low and value <= upper):
            sign = ">" if positive else ">="
            raise argparse.ArgumentTypeError(
                f"expected a finite number of seconds {sign} 0 and <= {upper:g}, got {text!r}"
            )
        return value

    return parse


def port(text: str) -> int:
    """argparse type: a TCP port 0 … 65535 (0: any free one)."""
    value = _whole_number(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port between 0 and 65535, got {value}")
    return value


def seed(text: str) -> int:
    """argparse type: a seed, a whole number 0 … 2**63 − 1 (numpy refuses negative ones)."""
    value = _whole_number(text)
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"expected a seed 0 … 2**63 − 1, got {value}")
    return value


MAX_SEEDS = 1000
"""the most seeds one ``--seeds`` names (a seed group of 1000 runs is far past this machine's
reach; the bound keeps ``--seeds 10**12`` from building a list of 10**12 seeds)"""


def seed_list(text: str) -> list[int]:
    """argparse type for ``--seeds``: ``N`` (seeds 0..N-1), ``A-B`` (A..B) or ``A,B,C``
    (at most `MAX_SEEDS` of them, counted before the list is built)."""
    text = text.strip()
    too_many = argparse.ArgumentTypeError(f"at most {MAX_SEEDS} seeds, got {text[:40]!r}")
    try:
        if "," in text:
            if text.count(",") >= MAX_SEEDS:
                raise too_many
            seeds = [int(s) for s in text.split(",") if s.strip()]
        elif "-" in text.lstrip("-"):
            first, _, last = text.partition("-")
            if int(last) - int(first) + 1 > MAX_SEEDS:
                raise too_many
            seeds = list(range(int(first), int(last) + 1))
        else:
            if int(text) > MAX_SEEDS:
                raise too_many
            seeds = list(range(int(text)))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected N (seeds 0..N-1), A-B or A,B,C, got {text!r}"
        ) from None
    if not seeds:
        raise argparse.ArgumentTypeError(
            f"{text!r} names no seed: N counts seeds (--seeds 1 is seed 0); A-B or A,B,C name them"
        )
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"expected distinct seeds >= 0, got {text!r}")
    return seeds


def seed_text(seeds: list[int]) -> str:
    """The ``--seeds`` text that :func:`seed_list` reads back as ``seeds`` (a recorded command
    must rerun the same seeds: seed 3 alone is ``3-3``, since ``3`` means seeds 0..2)."""
    if seeds == list(range(len(seeds))):
        return str(len(seeds))
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))


def add_config_setters(parser: Any) -> None:
    """``--operator`` and ``--set KEY=VALUE``: the config fields a command's flags do not name.

    One flag per field would be ~180 flags (issue 31); ``--set`` reaches every field of
    `gvdn.experiments.config.ExperimentConfig` by its dotted TOML name, checked as a config
    file's keys are (an unknown key or a wrong type: exit status 2)."""
    add_operator_option(parser, "operator.mode: who answers the robot's dialogs in training")
    parser.add_argument("--set", action="append", type=config_assignment, default=[],
                        dest="assignments", metavar="KEY=VALUE",
                        help="set a config field by its dotted TOML name, e.g. --set "
                        "dialog_dqn.warm_start_dialogs=2000 or --set operator.slot_error=0.05 "
                        "(VALUE is read as TOML, a bare word as a string; repeatable; applied "
                        "after --config and the other flags)")  # fmt: skip


def config_assignment(text: str) -> tuple[tuple[str, ...], Any]:
    """``KEY=VALUE`` of ``--set``: the dotted key's parts and the value read as TOML (``2000``,
    ``0.05``, ``true``, ``"a"``, ``[1, 2]``), or as a string when it is no TOML value
    (``person``)."""
    key, sep, raw = text.partition("=")
    parts = tuple(key.strip().split("."))
    if not sep or not all(parts):
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE with a dotted KEY, got {text!r}")
    if len(parts) > MAX_KEY_PARTS:
        raise argparse.ArgumentTypeError(f"expected a KEY of at most {MAX_KEY_PARTS} parts, "
                                         f"got {len(parts)}")  # fmt: skip
    try:
        parsed = parse_toml("--set", f"v = {raw}", "config value")
    except DataError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    except tomllib.TOMLDecodeError:
        return parts, raw.strip()
    if list(parsed) != ["v"]:  # 'variant="a"⏎seed = 3' would set more than KEY, or drop it
        raise argparse.ArgumentTypeError(f"expected one TOML value after {key.strip()}=, got "
                                         f"more (a newline?) in {text[:60]!r}")  # fmt: skip
    return parts, parsed["v"]


def add_operator_option(parser: Any, purpose: str) -> None:
    """``--operator simulated|person`` (docs/dialog.md §11)."""
    parser.add_argument("--operator", choices=MODES, metavar="|".join(MODES),
                        help=f"{purpose}: the paper's simulated operator (no noise), or a person-like one that "
                        "answers a repeated sentence with you_just_said and mishears objects and acts "
                        f"at {PERSON_NOISE:g} (--set operator.slot_error=P and operator.intent_error=P "
                        "say otherwise)")  # fmt: skip


def operator_overrides(args: Any) -> dict[str, Any]:
    """The ``[operator]`` fields of ``--operator``: simulated is the paper's operator, no noise;
    person mishears at TC-Bot's rate, `PERSON_NOISE`."""
    mode = getattr(args, "operator", None)
    if mode is None:
        return {}
    noise = PERSON_NOISE if mode == PERSON else 0.0  # the paper's operator hears exactly
    return {"mode": mode, "slot_error": noise, "intent_error": noise}


def config_overrides(args: Any, **flags: Any) -> dict[str, Any]:
    """The overrides of `gvdn.experiments.config.build_config`: the command's ``flags`` (None:
    not given), then ``--operator``, then every ``--set`` in order (the last word wins)."""
    operator = operator_overrides(args)
    out = merge(flags, {"operator": operator}) if operator else dict(flags)
    for parts, value in getattr(args, "assignments", None) or ():
        nested: Any = value
        for part in reversed(parts):
            nested = {part: nested}
        out = merge(out, nested)
    return out
