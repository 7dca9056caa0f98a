"""The examples run (a few hundred frames: their full runs are measured in docs/benchmarks.md)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_ppo_vector_smoke() -> None:
    spec = importlib.util.spec_from_file_location("ppo_vector", EXAMPLES / "ppo_vector.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.main(["--house", "procedural-0", "--total-timesteps", "512", "--num-envs", "8",
                          "--num-steps", "32", "--eval-episodes", "8", "--eval-every", "1"])  # fmt: skip
    assert result["frames"] == 512 and 0.0 <= result["greedy_success"] <= 1.0
