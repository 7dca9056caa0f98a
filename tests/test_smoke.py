"""The package imports, registers its environments and its CLI answers --help."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym

import gvdn
from gvdn.envs import ENV_IDS


def test_import_registers_envs() -> None:
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    assert gvdn.__version__


def test_cli_help_lists_every_command() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "gvdn", "--help"], capture_output=True, text=True, check=True
    ).stdout
    commands = ("houses", "perception", "data", "train", "evaluate", "reproduce", "plot", "demo")
    for command in (*commands, "bench"):
        assert command in out
