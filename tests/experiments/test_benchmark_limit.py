"""`gvdn bench --train --limit`: frames/s as a share of the limit of the update arithmetic."""

from __future__ import annotations

import pytest

from gvdn.experiments.train_throughput import gemm_rate, training_frames_per_s

from ..conftest import requires_data


def test_gemm_rate_is_a_positive_flop_rate() -> None:
    assert 1e8 < gemm_rate((64, 32, 16), seconds=0.02) < 1e13


@requires_data
@pytest.mark.parametrize("method", ["nav-dqn", "gvdn-d", "nav-a2c"])
def test_the_limit_is_the_update_arithmetic_at_the_gemm_rate(method: str) -> None:
    r = training_frames_per_s(method, "house-I", 10_000, limit=True)
    agents = {a["agent"]: a for a in r["arithmetic"]}
    assert set(agents) == ({"central", "dialog"} if method == "gvdn-d" else {"central"})
    central = agents["central"]
    frames = r["frames"]
    if method == "nav-a2c":  # one update per 5 steps of 10 robots: 50 rows
        assert central["shape"] == [50, 194, 64] and central["steps"] == frames // 50
        per_step = 4 * 50 * (194 * 64 + 64 * 5) + 4 * 50 * (194 * 64 + 64) + 2 * 10 * (194 * 64 + 64)
    else:  # the paper's schedule: one minibatch of 256 per 20 frames once learning starts
        assert central["shape"][0] == 256 and 0.045 < central["steps"] / frames <= 0.05
        a = 6 if method == "gvdn-d" else 5
        per_step = 6 * 256 * (194 * 100 + 100 * a)
    assert central["flop"] == per_step * central["steps"]
    seconds = sum(x["flop"] / (x["gemm_gflops"] * 1e9) for x in agents.values())
    assert r["limit_frames_per_s"] == pytest.approx(frames / seconds, rel=1e-3)
    assert r["share"] == pytest.approx(r["frames_per_s"] / r["limit_frames_per_s"], abs=2e-3)
    assert 0 < r["share"] < 1
