"""Published policies by name (`gvdn.experiments.published`): the index is computed from the
files, every committed policy has one name, and every command that takes a run takes it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gvdn.cli import main
from gvdn.errors import ConfigError
from gvdn.experiments.published import POLICY_FILE, published_policies, resolve_run

from ..conftest import REPO, requires_data

RESULTS = REPO / "docs" / "results"
NAME = "policies/line-of-sight_scene/gvdn-d__house-I__0"


def _run(root: Path, relative: str, house: str, rows: list[tuple[int, float]], unseen: float | None = None) -> Path:
    run = root / relative
    run.mkdir(parents=True)
    method, _, seed = run.name.split("__")
    (run / "config.toml").write_text(f'method = "{method}"\nhouse = "{house}"\nseed = {seed}\n')
    (run / "metrics.csv").write_text("frames,success_rate\n" + "".join(f"{f},{s}\n" for f, s in rows))
    (run / POLICY_FILE).write_bytes(b"x" * 2048)
    if unseen is not None:
        (run / "unseen.json").write_text(json.dumps({"success_rate": unseen}))
    return run


def test_the_index_is_read_from_the_files(tmp_path: Path) -> None:
    a = _run(tmp_path, "runs/line-of-sight_scene/gvdn-a__house-I__0", "house-I", [(0, 0.1), (500, 0.75)])
    b = _run(tmp_path, "xh/runs/los/nav-dqn__A,B,C__1", "A,B,C", [(0, 0.0), (900, 0.5)], unseen=0.25)
    c = _run(tmp_path, "old/runs/nav-a2c__house-II__2", "house-II", [(100, 0.5)])  # one-condition layout
    index = {p.name: p for p in published_policies(tmp_path)}
    assert list(index) == ["line-of-sight_scene/gvdn-a__house-I__0", "old/nav-a2c__house-II__2",
                           "xh/los/nav-dqn__A+2__1"]  # fmt: skip
    first, third = index["line-of-sight_scene/gvdn-a__house-I__0"], index["xh/los/nav-dqn__A+2__1"]
    assert (first.method, first.condition, first.trained_on, first.seed, first.frames) == (
        "gvdn-a", "line-of-sight_scene", "house-I", 0, 500)
    assert (first.figure, first.figure_source, first.size) == (0.75, "metrics.csv", 2048)
    assert (third.trained_on, third.figure, third.figure_source) == ("A,B,C", 0.25, "unseen.json")
    assert index["old/nav-a2c__house-II__2"].condition == ""
    assert [resolve_run(n, tmp_path) for n in index] == [a, c, b]
    assert resolve_run(str(a), tmp_path) == a  # a path is a path
    # a second list starting with A would share the short name: both keep their whole list
    _run(tmp_path, "xh/runs/los/nav-dqn__A,D,E__1", "A,D,E", [(0, 0.0)])
    assert {n for n in (p.name for p in published_policies(tmp_path)) if n.startswith("xh/")} == {
        "xh/los/nav-dqn__A,B,C__1", "xh/los/nav-dqn__A,D,E__1"}
    (b / POLICY_FILE).unlink()  # republished without it: gone from the index, no file to edit
    assert "xh/los/nav-dqn__A,B,C__1" not in {p.name for p in published_policies(tmp_path)}
    with pytest.raises(ConfigError, match=r"not a run directory, nor the name of a published policy"):
        resolve_run("xh/los/nav-dqn__A,B,C__1", tmp_path)


def test_every_committed_policy_has_one_name(capsys: pytest.CaptureFixture[str]) -> None:
    policies = published_policies(RESULTS)
    assert len(policies) == len(list(RESULTS.rglob(POLICY_FILE))) >= 124
    assert len({p.name for p in policies}) == len(policies)
    assert all(resolve_run(p.name, RESULTS) == p.run_dir for p in policies)
    assert all(len(p.name) <= 130 and p.figure == p.figure for p in policies)  # a figure for each
    assert main(["policies", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)["policies"]
    assert [p["name"] for p in listed] == [p.name for p in policies]
    assert main(["policies", "house-I__"]) == 0
    rows = capsys.readouterr().out.splitlines()[2:]
    assert NAME in "".join(rows) and all("house-I__" in r.split()[0] for r in rows)
    assert "last evaluation" in rows[0]
    assert main(["policies", "no-such-policy"]) == 2


@requires_data
def test_a_name_stands_for_its_run_directory(capsys: pytest.CaptureFixture[str]) -> None:
    import gvdn
    from gvdn.cli.operator_cmd import _robot

    policy = gvdn.load_policy(NAME)
    assert (policy.method, policy.trained_on, policy.seed) == ("gvdn-d", "house-I", 0)
    assert main(["evaluate", NAME, "--episodes", "5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["summary"]
    assert summary["method"] == "gvdn-d" and summary["episodes"] == 5
    assert _robot(NAME).policy.run_dirs == policy.run_dirs
    assert main(["evaluate", "policies/no/such"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gvdn policies" in err
