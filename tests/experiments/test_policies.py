"""Published policies: a finished run writes its networks alone, and a directory with only
them (no checkpoint) evaluates, demos and serves exactly as the run's last evaluation."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from gvdn.cli import main
from gvdn.errors import CheckpointError, ConfigError
from gvdn.experiments.config import build_config
from gvdn.experiments.policies import POLICY_FILE, load_policy, read_policy
from gvdn.experiments.runner import (
    CHECKPOINT_FILE,
    CONFIG_FILE,
    METRICS_FILE,
    read_metrics,
    train,
    train_group,
)

from ..conftest import DATA_DIR, requires_data

EVIDENCE = (CONFIG_FILE, METRICS_FILE, POLICY_FILE)


def _published(run: Path, to: Path) -> Path:
    """What a results tree holds of a run: its evidence and policy, no checkpoint."""
    to.mkdir(parents=True)
    for name in EVIDENCE:
        shutil.copyfile(run / name, to / name)
    return to


@requires_data
@pytest.mark.parametrize("method", ["gvdn-d", "nav-rbd-a2c"])
def test_a_published_policy_evaluates_to_its_runs_last_row(method: str, tmp_path: Path) -> None:
    config = build_config(method=method, house="house-I", frames=2000, eval_every=1000,
                          eval_episodes=30, data_dir=str(DATA_DIR))  # fmt: skip
    run = train(config, tmp_path / "run", tensorboard=False)
    policy = read_policy(run / POLICY_FILE)
    assert policy["frames"] == 2000
    names = {k for agent in policy["agents"] for k in agent}
    assert names <= {"q", "actor", "critic"}  # networks only: no buffer, optimizer or generator
    assert (run / POLICY_FILE).stat().st_size < 160_000  # docs/results/README.md's budget per run
    assert (run / POLICY_FILE).stat().st_size < (run / CHECKPOINT_FILE).stat().st_size
    published = _published(run, tmp_path / "published")
    last = float(read_metrics(run)[-1]["success_rate"])
    assert round(load_policy(published).evaluate().success_rate, 6) == last
    assert main(["evaluate", str(published)]) == 0
    assert main(["demo", "--run", str(published), "--out", str(tmp_path / "demo"), "--seed", "0"]) == 0


@requires_data
def test_a_seed_groups_policies_evaluate_in_their_group(tmp_path: Path) -> None:
    configs = [build_config(method="gvdn-d", house="house-I", seed=s, frames=1000, eval_every=1000,
                            eval_episodes=20, data_dir=str(DATA_DIR)) for s in (0, 1)]  # fmt: skip
    runs = train_group(configs, [tmp_path / str(s) for s in (0, 1)], tensorboard=False)
    published = [_published(r, tmp_path / "pub" / r.name) for r in runs]
    from gvdn.experiments.policies import load_policy_group

    result = load_policy_group(published).evaluate()
    for i, run in enumerate(runs):
        assert round(result.seed(i, 2).success_rate, 6) == float(read_metrics(run)[-1]["success_rate"])


@requires_data
def test_a_policy_is_checked_and_never_trained_on(tmp_path: Path) -> None:
    config = build_config(method="nav-dqn", house="house-I", frames=1000, eval_every=1000,
                          eval_episodes=10, data_dir=str(DATA_DIR))  # fmt: skip
    run = train(config, tmp_path / "run", tensorboard=False)
    published = _published(run, tmp_path / "published")
    with pytest.raises(ConfigError, match="published policy, not a checkpoint"):
        train(config, published, tensorboard=False)
    data = bytearray((published / POLICY_FILE).read_bytes())
    data[len(data) // 2 : len(data) // 2 + 200] = b"\xff" * 200
    (published / POLICY_FILE).write_bytes(bytes(data))
    with pytest.raises(CheckpointError):
        load_policy(published)
    (published / POLICY_FILE).unlink()
    with pytest.raises(ConfigError, match="no checkpoint yet"):
        load_policy(published)


@requires_data
def test_load_policy_acts_without_the_trainer(tmp_path: Path) -> None:
    """`gvdn.load_policy` (issue 31): a policy that acts and says what it was trained on, with
    nothing of training imported (no trainer, run directories' writer or grid), and the same
    greedy actions as the trained agent."""
    import subprocess
    import sys

    config = build_config(method="gvdn-a", house="house-I", frames=1000, eval_every=1000,
                          eval_episodes=10, data_dir=str(DATA_DIR))  # fmt: skip
    run = train(config, tmp_path / "run", tensorboard=False)
    published = _published(run, tmp_path / "published")
    script = f"""
import sys
import numpy as np
import gvdn
from gvdn.benchmark.run_policy import evaluate_run
from gvdn.web.run_robot import RunRobot
policy = gvdn.load_policy({str(published)!r})
assert (policy.method, policy.trained_on, policy.seed, policy.frames) == ("gvdn-a", "house-I", 0, 1000)
assert policy.features.startswith({config.task.visual!r})
obs = np.zeros(policy.obs_dim, dtype=np.float32)
assert 0 <= policy.act(obs) <= 5
RunRobot({str(published)!r})
policy.evaluate(5)
loaded = sorted(m for m in sys.modules if m.startswith("gvdn.experiments."))
training = {{"gvdn.experiments.training", "gvdn.experiments.runner", "gvdn.experiments.dialog_schedule",
            "gvdn.experiments.grid"}}
assert not training & set(loaded), loaded
print(",".join(loaded))
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    policy = load_policy(published)  # from policy.pt
    trained = load_policy(run)  # from the checkpoint: every network of the trained agents
    rows = np.random.default_rng(0).random((50, policy.obs_dim)).astype(np.float32)
    assert [policy.act(r) for r in rows] == [trained.act(r) for r in rows]
    assert np.array_equal(policy.central.probabilities(rows), trained.central.probabilities(rows))  # A2C: π


# -- issue 46, row 10: a crafted policy.pt is one line, never a traceback nor a silent cast


@pytest.fixture(scope="module")
def small_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = build_config(method="nav-dqn", house="procedural-0", frames=20, eval_every=20,
                          eval_episodes=1, n_envs=2)  # fmt: skip
    run = train(config, tmp_path_factory.mktemp("runs") / "run", tensorboard=False)
    return _published(run, tmp_path_factory.mktemp("published") / "run")


def _crafted(policy_run: Path, tmp_path: Path, change) -> Path:
    import torch

    from gvdn.experiments.storage import save_torch

    copy = tmp_path / "crafted"
    shutil.copytree(policy_run, copy)
    state = read_policy(copy / POLICY_FILE)
    name = next(iter(state["agents"][0]))
    change(state, name, torch)
    save_torch(copy / POLICY_FILE, state)  # a valid digest: only the contents are wrong
    return copy


CRAFTS = {
    "frames NaN": (lambda s, n, t: s.update(frames=float("nan")), "NaN or infinite"),
    "frames abc": (lambda s, n, t: s.update(frames="abc"), "frames must be a whole number"),
    "frames missing": (lambda s, n, t: s.pop("frames"), "frames must be a whole number"),
    "frames -5": (lambda s, n, t: s.update(frames=-5), "frames must be a whole number"),
    "frames 1e30": (lambda s, n, t: s.update(frames=10**30), "frames must be a whole number"),
    "float8": (lambda s, n, t: s["agents"][0].update({n: s["agents"][0][n].to(t.float8_e4m3fn)}),
               "must be a float32 tensor"),
    "scalar": (lambda s, n, t: s["agents"][0].update({n: t.tensor(0.5)}), "must be a float32 tensor"),
    "complex": (lambda s, n, t: s["agents"][0].update({n: s["agents"][0][n].to(t.complex64)}),
                "must be a float32 tensor"),
    "bool": (lambda s, n, t: s["agents"][0].update({n: s["agents"][0][n] > 0}), "must be a float32 tensor"),
    "int64": (lambda s, n, t: s["agents"][0].update({n: s["agents"][0][n].to(t.int64)}),
              "must be a float32 tensor"),
    "shape": (lambda s, n, t: s["agents"][0].update({n: s["agents"][0][n][:1]}), "does not fit the run"),
}


@pytest.mark.parametrize("craft", sorted(CRAFTS))
def test_a_crafted_policy_is_a_one_line_error(craft: str, small_policy: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    change, words = CRAFTS[craft]
    copy = _crafted(small_policy, tmp_path, change)
    assert main(["evaluate", str(copy), "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "policy.pt" in err and words in err and "\n" not in err, err
