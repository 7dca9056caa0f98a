"""``--set KEY=VALUE`` reaches every config field by its dotted TOML name (issue 31 (7)).

It replaced one flag per TC-Bot field (``--warm-start``, ``--refresh-every``, ``--slot-error``,
``--intent-error``): a field is set as a config file sets it, and checked the same way.
"""

from __future__ import annotations

import argparse

import pytest

from gvdn.cli import build_parser, main
from gvdn.cli.common import config_assignment, config_overrides
from gvdn.experiments.config import build_config


def _config(*argv: str):
    args = build_parser().parse_args(["train", *argv])
    return build_config(args.config, **config_overrides(args, method=args.method, seed=args.seed))


def test_values_are_read_as_toml_and_a_bare_word_as_a_string() -> None:
    assert config_assignment("dialog_dqn.warm_start_dialogs=2000") == (("dialog_dqn", "warm_start_dialogs"), 2000)
    assert config_assignment("operator.slot_error=0.05") == (("operator", "slot_error"), 0.05)
    assert config_assignment("dialog_dqn.new_informs_only=true") == (("dialog_dqn", "new_informs_only"), True)
    assert config_assignment("operator.mode=person") == (("operator", "mode"), "person")
    assert config_assignment('variant="a b"') == (("variant",), "a b")
    for bad in ("operator.mode", "=1", "operator..mode=1", ".x=1"):
        with pytest.raises(argparse.ArgumentTypeError):
            config_assignment(bad)


def test_set_fields_reach_the_config_after_the_flags_and_the_last_word_wins() -> None:
    config = _config("--method", "gvdn-d", "--seed", "4", "--set", "dialog_dqn.warm_start_dialogs=60",
                     "--set", "dialog_dqn.refresh_every_dialogs=40", "--set", "seed=7",
                     "--operator", "person", "--set", "operator.slot_error=0.1",
                     "--set", "dialog_dqn.warm_start_dialogs=80")  # fmt: skip
    assert config.dialog_dqn.warm_start_dialogs == 80 and config.dialog_dqn.refresh_every_dialogs == 40
    assert config.seed == 7  # --set is applied after the flags
    assert config.operator.mode == "person"
    assert config.operator.slot_error == 0.1 and config.operator.intent_error == 0.05  # --operator's noise


def test_the_flags_own_dicts_are_not_changed() -> None:
    task = {"perception": {"mode": "annotated"}}
    args = build_parser().parse_args(["train", "--set", "task.perception.radius=3.0"])
    out = config_overrides(args, task=task)
    assert out["task"] == {"perception": {"mode": "annotated", "radius": 3.0}}
    assert task == {"perception": {"mode": "annotated"}}


@pytest.mark.parametrize(
    ("assignment", "words"),
    [
        ("dialog_dqn.warm_starts=60", "unknown config field 'dialog_dqn.warm_starts'"),
        ("operator.slot_error=loud", "operator.slot_error"),
        ("operator.slot_error=2", "operator.slot_error"),
    ],
)
def test_a_bad_setting_is_one_line_and_exit_status_2(assignment: str, words: str, capsys, tmp_path) -> None:
    status = main(["train", "--method", "gvdn-d", "--set", assignment, "--out", str(tmp_path / "run"),
                   "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert status == 2 and words in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists()


def test_a_setting_without_a_key_is_an_argparse_error(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["train", "--set", "warm_start_dialogs"])
    assert stop.value.code == 2
    assert "argument --set: expected KEY=VALUE" in capsys.readouterr().err


def test_a_value_that_is_more_than_one_toml_value_is_refused(capsys) -> None:
    """Issue 46, row 16: 'variant="a"⏎seed = 3' set variant and silently dropped the rest."""
    with pytest.raises(argparse.ArgumentTypeError, match="one TOML value"):
        config_assignment('variant="a"\nseed = 3')
    with pytest.raises(SystemExit) as stop:
        main(["train", "--set", 'variant="a"\nseed = 3'])
    assert stop.value.code == 2 and "one TOML value" in capsys.readouterr().err


_QUICK = ["--method", "nav-dqn", "--house", "procedural-0", "--eval-episodes", "1", "--no-progress"]


@pytest.mark.parametrize(("argv", "words"), [
    (["--house", " house-I ", "--frames", "2", "--eval-every", "2", "--n-envs", "2"],
     "house must be house names joined by commas"),
    (["--set", 'task.targets=["bed", "bed"]', "--frames", "2", "--eval-every", "2", "--n-envs", "2"],
     "task.targets must name each category once"),
    (["--frames", "201", "--eval-every", "100", "--n-envs", "2"],
     "frames (201) must be a multiple of n_envs (2)"),
])  # fmt: skip
def test_cosmetic_config_slips_are_refused(argv: list[str], words: str, capsys, tmp_path) -> None:
    """Issue 46, row 16: a spaced house name, a repeated target, frames the steps overshoot."""
    status = main(["train", *_QUICK, *argv, "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and words in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "run").exists()
