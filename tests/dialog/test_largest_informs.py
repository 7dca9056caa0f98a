"""`dialog_dqn.largest_informs` (ours, docs/experiments.md): a dialog that informs only one of
the K largest seen objects not yet informed, its Objs graded by size rank. The mask reads the
state alone (numpy and torch alike), one dialog and a batch encode the same graded state, and
the learned dialog beats the script it starts from."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gvdn.agents.dialog_dqn import DialogDQNConfig
from gvdn.agents.dqn import reads_size_rank
from gvdn.agents.registry import build_learned_dialog
from gvdn.dialog.acts import action_names
from gvdn.dialog.batch import DialogBatch
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.session import DialogSession
from gvdn.dialog.state import visible_categories
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import choose_targets

from ..conftest import requires_all_scans


def _busiest_viewpoint(house: House) -> tuple[int, list[str]]:
    vocabulary = dialog_vocabulary(house)
    v = max(range(house.n_viewpoints),
            key=lambda i: len([c for c in visible_categories(house, i, None) if c in vocabulary]))  # fmt: skip
    return v, [c for c in visible_categories(house, v, None) if c in vocabulary]


@pytest.mark.parametrize("k", [1, 3])
def test_the_mask_keeps_the_k_largest_objects_not_yet_informed(house_ii: House, k: int) -> None:
    v, seen = _busiest_viewpoint(house_ii)
    assert len(seen) > k + 2
    names = action_names(dialog_vocabulary(house_ii))
    config = OperatorConfig(max_commands=1, max_turns=50)
    session = DialogSession(house_ii, choose_targets(house_ii)[0], v * N_VIEWS, config, objs_by_size=True)
    agent = build_learned_dialog(DialogDQNConfig(largest_informs=k), len(session.observation()), len(names), [0])
    assert reads_size_rank(agent)
    mask = agent.action_mask

    def allowed() -> set[str]:
        obs = session.observation()
        by_numpy = mask.allowed(obs)
        assert np.array_equal(by_numpy, mask.allowed(torch.from_numpy(obs)).numpy())
        return {names[i] for i in np.flatnonzero(by_numpy)}

    assert allowed() == {"greeting", "closing", *(f"inform({c})" for c in seen[:k])}
    session.step(names.index("greeting"))
    said: list[str] = []
    for _ in range(3):  # say the smallest allowed: the larger ones stay allowed
        if session.done:
            break
        left = [s for s in seen if s not in said]
        assert allowed() == {"closing", *(f"inform({s})" for s in left[:k])}
        c = left[: k][-1]
        session.step(names.index(f"inform({c})"))
        said.append(c)


def test_one_dialog_and_a_batch_encode_the_same_graded_objs(house_ii: House) -> None:
    v, seen = _busiest_viewpoint(house_ii)
    targets = list(choose_targets(house_ii))
    session = DialogSession(house_ii, targets[0], v * N_VIEWS, objs_by_size=True)
    batch = DialogBatch(house_ii, targets, 1)
    batch.objs_by_size = True
    batch.start(np.array([0]), np.array([v * N_VIEWS]), np.array([0]))
    assert np.array_equal(session.observation(), batch.vectors[0])
    objs = session.state.layout.objs
    graded = session.observation()[objs : objs + session.state.layout.n_categories]
    expected = np.float32(1.0) / (1 + np.arange(len(seen), dtype=np.float32))
    assert np.array_equal(np.sort(graded[graded > 0])[::-1], expected)
    names = session.action_names
    for act in ("greeting", f"inform({seen[2]})", f"inform({seen[0]})"):
        if session.done:
            break
        session.step(names.index(act))
        batch.step(np.array([0]), np.array([names.index(act)]))
        assert np.array_equal(session.observation(), batch.vectors[0])
    plain = DialogBatch(house_ii, targets, 1)
    plain.start(np.array([0]), np.array([v * N_VIEWS]), np.array([0]))
    assert set(np.unique(plain.vectors[0, objs : objs + len(graded)]).tolist()) == {0.0, 1.0}


@requires_all_scans
def test_the_learned_dialog_beats_the_script_it_warm_starts_from() -> None:
    """On an R2R train scan (docs/experiments.md): trained alone for 20,000 turns with
    configs/xh-largest3.toml, the greedy dialog succeeds from more probe viewpoints than the RBD
    script and misleads from fewer (measured: 29 and 0 against 26 and 4, ceiling 34)."""
    from pathlib import Path

    from gvdn.experiments.config import load_config
    from gvdn.experiments.dialog_alone import train_dialog_alone
    from gvdn.world.loaders import load_house

    config = load_config(Path(__file__).resolve().parents[2] / "configs/xh-largest3.toml")
    result = train_dialog_alone(load_house("HxpKQynjfin"), config, 20_000)
    assert result["success"] >= result["script"]["success"] + 2
    assert result["misled"] < result["script"]["misled"]


def test_tied_informs_learn_one_value_for_every_inform(house_ii: House) -> None:
    """`dialog_dqn.tied_informs` (ours): the network has one output for all informs, every
    inform's Q is that output, the greedy inform is the largest seen object not yet informed,
    stored informs train the shared output, and the TD target's mask or-s the informs."""
    from gvdn.agents.base import Transitions
    from gvdn.dialog.acts import SLOTLESS_ROBOT_ACTS

    v, seen = _busiest_viewpoint(house_ii)
    names = action_names(dialog_vocabulary(house_ii))
    first = len(SLOTLESS_ROBOT_ACTS)
    session = DialogSession(house_ii, choose_targets(house_ii)[0], v * N_VIEWS, objs_by_size=True)
    session.step(names.index("greeting"))
    config = DialogDQNConfig(largest_informs=1, tied_informs=True, batch_size=4, learning_starts=0, lr=1e-3)
    agent = build_learned_dialog(config, len(session.observation()), len(names), [0])
    assert agent.q.shape[2] == first + 1
    obs = session.observation()[None]
    q = agent.q_values(obs, np.array([0]))
    assert q.shape == (1, len(names))
    assert np.all(q[0, first:] == q[0, first])
    compact_allowed = agent.tied.allowed(torch.from_numpy(obs)).numpy()
    assert compact_allowed.shape == (1, first + 1) and compact_allowed[0, first]
    act = int(agent.act(obs, np.array([0]), explore=False, progress=1.0)[0])
    assert names[act] in {"closing", f"inform({seen[0]})"}
    inform = names.index(f"inform({seen[0]})")
    n = 8
    ones = np.ones(n, dtype=bool)
    step = Transitions(seeds=np.zeros(n, dtype=np.int64), obs=np.repeat(obs, n, 0), actions=np.full(n, inform),
                       rewards=np.full(n, 40.0), next_obs=np.repeat(obs, n, 0), terminated=ones,
                       truncated=~ones, learn=ones, chosen=ones)  # fmt: skip
    agent.observe(step)
    assert set(agent.buffer.action[0, :n].tolist()) == {first}
    before = agent.q_values(obs, np.array([0]))[0]
    agent.train_steps(np.array([200]))
    after = agent.q_values(obs, np.array([0]))[0]
    assert after[inform] > before[inform] + 10  # the shared output moved toward the reward
    assert np.all(after[first:] == after[inform])
    assert names[int(agent.act(obs, np.array([0]), explore=False, progress=1.0)[0])] == f"inform({seen[0]})"


def test_tied_informs_need_the_largest_one() -> None:
    from gvdn.errors import ConfigError

    with pytest.raises(ConfigError, match="tied_informs needs largest_informs = 1"):
        DialogDQNConfig(largest_informs=3, tied_informs=True)
    with pytest.raises(ConfigError, match="tied_informs"):
        DialogDQNConfig(tied_informs=True)
