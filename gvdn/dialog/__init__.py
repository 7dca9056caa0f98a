"""What can be said and by whom: dialog acts, the simulated operator, dialog state, the
rule-based dialog and natural-language templates. No Gymnasium, no torch."""

from __future__ import annotations

from gvdn.dialog.acts import DialogAct, action_names, robot_actions
from gvdn.dialog.nlg import render, render_transcript
from gvdn.dialog.operator import Operator, OperatorConfig
from gvdn.dialog.rule_policy import RuleDialogPolicy, RuleTrigger, TriggerConfig
from gvdn.dialog.session import (
    DialogPolicy,
    DialogResult,
    DialogRewards,
    DialogSession,
    Turn,
    run_dialog,
)
from gvdn.dialog.state import DialogState, state_dim, visible_categories

__all__ = [
    "DialogAct",
    "DialogPolicy",
    "DialogResult",
    "DialogRewards",
    "DialogSession",
    "DialogState",
    "Operator",
    "OperatorConfig",
    "RuleDialogPolicy",
    "RuleTrigger",
    "TriggerConfig",
    "Turn",
    "action_names",
    "render",
    "render_transcript",
    "robot_actions",
    "run_dialog",
    "state_dim",
    "visible_categories",
]
