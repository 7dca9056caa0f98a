"""`gvdn evaluate --json --trajectories FILE`: R2R's trajectory layout (Matterport3DSimulator's
tasks/R2R/eval.py: ``[{"instr_id": str, "trajectory": [[viewpoint, heading, elevation], ...]}]``),
one entry per episode of our JSON, the viewpoints of its ``path`` in order, start included."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gvdn.cli import main
from gvdn.envs.setup import resolve_house
from gvdn.experiments.config import build_config
from gvdn.experiments.runner import train


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = build_config(method="nav-rbd-dqn", house="procedural-0", frames=300, eval_every=300, eval_episodes=4)
    return train(config, tmp_path_factory.mktemp("traj") / "run", tensorboard=False)


def _check(trajectories: list, records: list, house_name: str) -> None:
    house = resolve_house(house_name)
    assert [t["instr_id"] for t in trajectories] == [str(i) for i in range(len(records))]
    for t, r in zip(trajectories, records, strict=True):
        steps = t["trajectory"]
        assert [s[0] for s in steps] == r["path"] and steps[0][0] == r["start_pose"][0]
        _, heading, elevation = r["start_pose"]
        assert steps[0][1:] == [pytest.approx(math.radians(30 * heading)), pytest.approx(math.radians(30 * (elevation - 1)))]
        assert all(0 <= s[1] < 2 * math.pi and abs(s[2]) <= math.radians(30) for s in steps)
        ids = [s[0] for s in steps]
        assert all(b in house.viewpoint(a).neighbors for a, b in zip(ids, ids[1:], strict=False))


def test_evaluate_writes_r2rs_trajectories_beside_its_json(run: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "trajectories.json"
    assert main(["evaluate", str(run), "--episodes", "6", "--json", "--trajectories", str(out)]) == 0
    records = json.loads(capsys.readouterr().out)["episodes"]
    trajectories = json.loads(out.read_text())  # docs/benchmark.md reads it back like this
    assert len(trajectories) == len(records) == 6 and any(len(t["trajectory"]) > 1 for t in trajectories)
    _check(trajectories, records, "procedural-0")


def test_an_episode_files_trajectories_too(run: Path, tmp_path: Path, capsys) -> None:
    episodes, out = tmp_path / "episodes.json", tmp_path / "t.json"
    assert main(["episodes", "--house", "procedural-0", "--n", "5", "--out", str(episodes)]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", str(episodes), "--json", "--trajectories", str(out)]) == 0
    records = json.loads(capsys.readouterr().out)["episodes"]
    _check(json.loads(out.read_text()), records, "procedural-0")
    assert main(["evaluate", "--baseline", "random", "--house", "procedural-0", "--trajectories", str(out)]) == 2
