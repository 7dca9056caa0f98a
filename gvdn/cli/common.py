"""Options and helpers shared by several commands.

The parsers (`gvdn.cli.parsers`) import this module, so it stays light: argparse, the json and
math modules and the light `gvdn.world.loaders` and `gvdn.dialog.operator`, nothing that
imports torch or the training code (tests/test_cli_imports.py).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from typing import Any

from gvdn.dialog.operator import MODES, PERSON, PERSON_NOISE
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
    """Print one JSON document."""
    json.dump(data, sys.stdout, indent=2)
    sys.stdout.write("\n")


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


def add_tcbot_options(parser: Any) -> None:
    """TC-Bot's training of the dialog agent (docs/dialog.md §10): flags over the config's
    ``[dialog_dqn]`` and ``[operator]`` fields."""
    parser.add_argument("--warm-start", type=_non_negative_int, metavar="DIALOGS",
                        help="dialog_dqn.warm_start_dialogs: RBD-script dialogs in the dialog replay "
                        "before learning (0: off, the default)")
    parser.add_argument("--refresh-every", type=_non_negative_int, metavar="DIALOGS",
                        help="dialog_dqn.refresh_every_dialogs: TC-Bot's replay refresh after every "
                        "this many training dialogs (0: off, the default)")
    parser.add_argument("--slot-error", type=_probability, metavar="P",
                        help="operator.slot_error: probability that the operator mishears an "
                        "informed object (default 0)")
    parser.add_argument("--intent-error", type=_probability, metavar="P",
                        help="operator.intent_error: probability that the operator mishears the act "
                        "(default 0)")
    add_operator_option(parser, "operator.mode: who answers the robot's dialogs in training")


def add_operator_option(parser: Any, purpose: str) -> None:
    """``--operator simulated|person`` (docs/dialog.md §11)."""
    parser.add_argument("--operator", choices=MODES, metavar="|".join(MODES),
                        help=f"{purpose}: the paper's simulated operator (no noise), or a person-like one that "
                        "answers a repeated sentence with you_just_said and mishears objects and acts "
                        f"at {PERSON_NOISE:g} unless --slot-error/--intent-error say otherwise")  # fmt: skip


def operator_overrides(args: Any) -> dict[str, Any]:
    """The ``[operator]`` fields of ``--operator`` (simulated: the paper's, no noise; person:
    TC-Bot's noise, `PERSON_NOISE`) and of ``--slot-error``/``--intent-error`` where the parser
    has them (they win)."""
    out: dict[str, Any] = {}
    mode = getattr(args, "operator", None)
    if mode is not None:  # the paper's operator hears exactly; a person mishears
        noise = PERSON_NOISE if mode == PERSON else 0.0
        out.update(mode=mode, slot_error=noise, intent_error=noise)
    for key, flag in (("slot_error", "slot_error"), ("intent_error", "intent_error")):
        if getattr(args, flag, None) is not None:
            out[key] = getattr(args, flag)
    return out


def tcbot_overrides(args: Any) -> dict[str, Any]:
    """The ``dialog_dqn`` and ``operator`` overrides of `add_tcbot_options`'s flags."""
    dialog = {k: v for k, v in (("warm_start_dialogs", args.warm_start),
                                ("refresh_every_dialogs", args.refresh_every)) if v is not None}
    return {"dialog_dqn": dialog or None, "operator": operator_overrides(args) or None}


def _non_negative_int(text: str) -> int:
    value = _whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a probability, got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {value}")
    return value
