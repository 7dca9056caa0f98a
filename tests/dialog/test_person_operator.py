"""The dialog vocabulary of objects a person can place, and the person-like operator
(docs/dialog.md §11): the rule, the plan and the operator's map agreeing on every house, and
``you_just_said`` for a repeated sentence in one dialog and in a batch alike."""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.dialog.acts import action_names
from gvdn.dialog.batch import DialogBatch
from gvdn.dialog.operator import OperatorConfig, PersonLikeOperator, operator_class, room_masks
from gvdn.dialog.session import DialogSession, run_dialog
from gvdn.dialog.state import visible_categories
from gvdn.dialog.vocabulary import OBJECTS, REVERIE, dialog_vocabulary, excluded_because
from gvdn.errors import ConfigError
from gvdn.web.floor_plan import house_plan
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import choose_targets

from ..conftest import requires_all_scans


@pytest.mark.parametrize(
    ("label", "why"),
    [
        ("floor/other room", "note"), ("handrail /otherroom", "note"), ("sink / basin", "note"),
        ("shelf /w books", "note"), ("wall \\other room", "note"), ("other room", "note"),
        ("unknown clutter", "catch-all"), ("objects", "catch-all"), ("kitchen stuff", "catch-all"),
        ("shower wall", "structure"), ("closet floor", "structure"), ("wall behind", "structure"),
        ("column", "structure"), ("ceiling", "structure"),
        ("floor lamp", None), ("ceiling fan", None), ("wall clock", None), ("fireplace", None),
        ("stair rail", None), ("window", None),
    ],
)  # fmt: skip
def test_the_rule_keeps_objects_and_drops_notes_catch_alls_and_structure(label: str, why: str | None) -> None:
    assert excluded_because(label) == why


def test_the_paper_houses_lose_their_pseudo_categories(house_i: House, house_ii: House) -> None:
    """The label the issue's person could not place is gone; every other label stays."""
    assert "floor/other room" in dialog_vocabulary(house_ii, REVERIE)
    assert "floor/other room" not in dialog_vocabulary(house_ii)
    assert set(dialog_vocabulary(house_i, REVERIE)) - set(dialog_vocabulary(house_i)) == {"handrail /otherroom"}
    assert len(dialog_vocabulary(house_ii)) == len(house_ii.vocabulary) - 1
    with pytest.raises(ConfigError, match="unknown dialog vocabulary 'words'"):
        dialog_vocabulary(house_i, "words")
    with pytest.raises(ConfigError, match="mode"):
        OperatorConfig(mode="robot")


def _plan_agrees_with_the_operator(house: House) -> None:
    """Every category the plan draws in a room is one the operator's map holds there, and the
    other way round, for the objects vocabulary; the plan draws nothing the robot cannot say
    (but its targets)."""
    vocabulary = set(dialog_vocabulary(house))
    plan = house_plan(house, choose_targets(house))
    masks = room_masks(house)
    for room in plan["rooms"]:
        drawn = set(room["categories"])
        assert drawn <= vocabulary, (house.name, room["name"], drawn - vocabulary)
        held = {c for c in vocabulary if masks.get(c, 0) >> room["id"] & 1}
        assert drawn == held, (house.name, room["name"])
    for obj in plan["objects"]:
        assert obj["category"] in vocabulary or obj["target"], (house.name, obj["category"])
        assert masks[obj["category"]] >> obj["room"] & 1


def test_the_plan_and_the_operator_agree_on_the_paper_houses(real_house: House) -> None:
    _plan_agrees_with_the_operator(real_house)


@requires_all_scans
def test_the_plan_and_the_operator_agree_on_every_scan(data_dir: object) -> None:
    from gvdn.world.loaders import load_houses

    houses = load_houses(None, data_dir)
    assert len(houses) == 90
    for house in houses:
        _plan_agrees_with_the_operator(house)


def _ends_at_once(house: House, target: object, v: int, act: str) -> bool:
    session = DialogSession(house, target, v * N_VIEWS)  # type: ignore[arg-type]
    session.step(session.action_names.index(act))
    return session.done


def test_a_repeated_sentence_gets_you_just_said(house_ii: House) -> None:
    """A person answers the same inform a second time with "you just said that", and learns
    nothing new from it; the simulated operator asks for an object again."""
    target = choose_targets(house_ii)[0]
    # a viewpoint and a seen object whose inform leaves several rooms (the dialog goes on)
    v, said = next(
        (v, f"inform({c})")
        for v in range(house_ii.n_viewpoints)
        for c in visible_categories(house_ii, v, None)
        if c in dialog_vocabulary(house_ii) and not _ends_at_once(house_ii, target, v, f"inform({c})")
    )
    replies = {}
    for mode in ("simulated", "person"):
        config = OperatorConfig(mode=mode)
        assert (operator_class(config) is PersonLikeOperator) == (mode == "person")
        session = DialogSession(house_ii, target, v * N_VIEWS, config)
        index = session.action_names.index(said)
        session.step(index)
        first = session.operator.last_act
        session.step(index)
        replies[mode] = (first.name, session.operator.last_act.name, session.result().repeated_turns)
    assert replies["simulated"][1] == replies["simulated"][0]
    assert replies["person"][1].startswith("you_just_said")
    assert replies["person"][2] == replies["simulated"][2] == 1


def test_the_person_like_operator_plays_alike_in_a_batch_and_in_sessions(real_house: House) -> None:
    """Scripts with repeats (every visible object twice, random acts) played by `DialogBatch`
    in person mode and by `PersonLikeOperator` sessions: the same replies, states, rewards,
    results and repeat counts."""
    config = OperatorConfig(mode="person")
    names = action_names(dialog_vocabulary(real_house))
    rng = np.random.default_rng(11)
    targets = choose_targets(real_house)
    cases = []
    for v in range(real_house.n_viewpoints):
        seen = [c for c in visible_categories(real_house, v, None) if c in dialog_vocabulary(real_house)]
        twice = [f"inform({c})" for c in seen for _ in range(2)]
        pose = v * N_VIEWS + int(rng.integers(N_VIEWS))
        for script in (["greeting", *twice, "closing"], [names[i] for i in rng.integers(len(names), size=20)]):
            cases.append((int(rng.integers(len(targets))), pose, [names.index(a) for a in script]))
    batch = DialogBatch(real_house, targets, len(cases), config, record=True)
    batch.start(np.arange(len(cases)), np.array([c[1] for c in cases]), np.array([c[0] for c in cases]))
    sessions = [DialogSession(real_house, targets[t], pose, config) for t, pose, _ in cases]
    echoes = 0
    for turn in range(max(len(c[2]) for c in cases)):
        live = [r for r in range(len(cases)) if not batch.done[r] and turn < len(cases[r][2])]
        if not live:
            break
        rewards = batch.step(np.array(live), np.array([cases[r][2][turn] for r in live]))
        for r, reward in zip(live, rewards.tolist(), strict=True):
            assert sessions[r].step(cases[r][2][turn]) == reward
            np.testing.assert_array_equal(batch.vectors[r], sessions[r].observation())
            echoes += sessions[r].operator.last_act.act == "you_just_said"
    for r, s in enumerate(sessions):
        assert batch.result(r) == s.result(), cases[r]
        assert batch.repeats[r] == s.result().repeated_turns
    assert echoes > 0


def test_the_rule_dialog_never_repeats_and_is_answered_alike(house_ii: House) -> None:
    """The RBD script informs each object once: the person-like operator answers it as the
    simulated one does (without noise), from every viewpoint."""
    from gvdn.dialog.rule_policy import RuleDialogPolicy

    target = choose_targets(house_ii)[0]
    for v in range(house_ii.n_viewpoints):
        plays = [run_dialog(house_ii, target, v * N_VIEWS, RuleDialogPolicy(), config=OperatorConfig(mode=m))
                 for m in ("simulated", "person")]  # fmt: skip
        assert plays[0].transcript == plays[1].transcript
        assert plays[0].repeated_turns == 0


def test_the_objects_rule_is_the_default_and_a_saved_config_without_it_is_reverie() -> None:
    from gvdn.experiments.config import saved_config

    assert OperatorConfig().vocabulary == OBJECTS
    assert saved_config({"method": "gvdn-a", "operator": {"max_turns": 20}}).operator.vocabulary == REVERIE


def test_the_cli_lists_the_vocabulary_and_plays_the_person_like_operator(
    capsys: pytest.CaptureFixture[str], data_dir: object
) -> None:
    import json

    from gvdn.cli import main

    assert main(["houses", "--house", "house-II", "--vocabulary", "--json", "--data-dir", str(data_dir)]) == 0
    listing = json.loads(capsys.readouterr().out)["houses"][0]
    assert listing["left_out"] == {"floor/other room": "note"} and len(listing["vocabulary"]) == 37
    args = ["evaluate", "--baseline", "ask-new-viewpoint", "--house", "house-II", "--seeds", "1",
            "--episodes", "10", "--json"]  # fmt: skip
    summaries = {}
    for mode in ("simulated", "person"):
        assert main([*args, "--operator", mode]) == 0
        summaries[mode] = json.loads(capsys.readouterr().out)["summary"]
    assert summaries["person"]["operator"] == "person" and summaries["simulated"]["operator"] == "simulated"
    assert summaries["simulated"]["repeated_share"] == 0.0  # the script never repeats itself
    with pytest.raises(SystemExit):
        main([*args, "--operator", "robot"])


def test_the_new_informs_mask_allows_only_what_adds_to_the_dialog(house_ii: House) -> None:
    """`dialog_dqn.new_informs_only`: a greeting at the first turn, informs of seen objects not
    yet informed, closing always; nothing else; read from the state alone."""
    from gvdn.agents.dialog_dqn import DialogDQNConfig
    from gvdn.agents.registry import build_learned_dialog

    vocabulary = dialog_vocabulary(house_ii)
    names = action_names(vocabulary)
    v = max(range(house_ii.n_viewpoints),
            key=lambda i: len([c for c in visible_categories(house_ii, i, None) if c in vocabulary]))  # fmt: skip
    seen = [c for c in visible_categories(house_ii, v, None) if c in vocabulary]
    session = DialogSession(house_ii, choose_targets(house_ii)[0], v * N_VIEWS,
                            OperatorConfig(mode="person", max_commands=1))  # fmt: skip
    agent = build_learned_dialog(DialogDQNConfig(new_informs_only=True), len(session.observation()), len(names), [0])
    mask = agent.action_mask

    def allowed() -> set[str]:
        return {names[i] for i in np.flatnonzero(mask.allowed(session.observation()))}

    assert allowed() == {"greeting", "closing", *(f"inform({c})" for c in seen)}
    session.step(names.index("greeting"))
    assert allowed() == {"closing", *(f"inform({c})" for c in seen)}
    said: list[str] = []
    for c in seen:
        if session.done:
            break
        session.step(names.index(f"inform({c})"))
        said.append(c)
        assert allowed() == {"closing", *(f"inform({s})" for s in seen if s not in said)}
    assert session.result().repeated_turns == 0


def test_the_published_person_dialog_adds_information_when_asked() -> None:
    """Issue 33's bar, on the published GVDN-A policy trained against the person-like operator
    (docs/results/person-dialog/): with the person-like operator it succeeds in at least the
    46 % of dialogs the rule robot reached with a person, and repeats no sentence but a
    ``closing`` the operator misheard (TC-Bot's noise: the dialog goes on, and it closes again)."""
    import argparse
    from dataclasses import replace
    from pathlib import Path

    from gvdn.cli.common import operator_overrides
    from gvdn.experiments.policies import load_policy

    run = Path(__file__).resolve().parents[2] / "docs/results/person-dialog/runs/line-of-sight_scene_person-dialog/gvdn-a__house-II__0"
    trainer = load_policy(run)

    fields = operator_overrides(argparse.Namespace(operator="person"))
    trainer.config = replace(trainer.config, operator=replace(trainer.config.operator, **fields))
    summary = trainer.evaluate(100).dialog_summary()
    assert summary["dialog_success"] >= 0.46 and summary["repeated_share"] <= 0.01, summary
