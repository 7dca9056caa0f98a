"""Optional TensorBoard logging of the evaluation rows (when ``tensorboard`` is installed).

The metrics file is the record; TensorBoard is a convenience. Tags follow CleanRL/SB3's
``<split>/<name>`` convention.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

TAGS: dict[str, str] = {
    "success_rate": "eval/success_rate",
    "mean_reward": "eval/mean_reward",
    "mean_cost": "eval/mean_cost",
    "eval_dialogs_per_episode": "eval/dialogs_per_episode",
    "successful_dialogs_in_window": "train/successful_dialogs",
    "dialogs_in_window": "train/dialogs",
    "misled_dialogs_in_window": "train/misled_dialogs",
    "mean_dialog_turns": "train/mean_dialog_turns",
    "episodes_in_window": "train/episodes",
    "dialogs_per_episode": "train/dialogs_per_episode",
    "train_success_rate": "train/success_rate",
    "td_loss": "losses/td_loss",
    "mean_q": "losses/q_values",
    "policy_loss": "losses/policy_loss",
    "value_loss": "losses/value_loss",
    "entropy": "losses/entropy",
    "dialog_td_loss": "losses/dialog_td_loss",
    "dialog_mean_q": "losses/dialog_q_values",
    "wall_seconds": "time/wall_seconds",
}
LOG_DIR = "tensorboard"


class TensorBoardLog:
    """Writes each metrics row to ``RUN_DIR/tensorboard``; does nothing without tensorboard."""

    def __init__(self, run_dir: Path, enabled: bool = True) -> None:
        self.writer: Any = None
        if not enabled:
            return
        try:
            from torch.utils.tensorboard import SummaryWriter  # deferred: an optional extra
        except ImportError:  # tensorboard is an optional extra
            log.debug("tensorboard not installed: no TensorBoard logs")
            return
        self.writer = SummaryWriter(str(run_dir / LOG_DIR))

    def row(self, row: dict[str, Any]) -> None:
        """Log one evaluation row at its frame count."""
        if self.writer is None:
            return
        for column, tag in TAGS.items():
            if row.get(column, "") != "":
                self.writer.add_scalar(tag, float(row[column]), int(row["frames"]))
        self.writer.flush()

    def close(self) -> None:
        """Close the writer."""
        if self.writer is not None:
            self.writer.close()
