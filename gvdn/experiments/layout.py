"""A run directory's layout, once: its name and the names of its files.

`gvdn.experiments.runner` writes these files, the grid, the reports, the evidence bundle and
the web robot read them; all take the names from here.
"""

from __future__ import annotations

from gvdn.world.house_sets import houses_label

CONFIG_FILE = "config.toml"
METRICS_FILE = "metrics.csv"
CHECKPOINT_FILE = "checkpoint.pt"
PENDING_FILE = "checkpoint.pt.pending"
DONE_FILE = "done"
VOCABULARY_FILE = "vocabulary.json"
"""the run's houses and its dialog vocabulary (the union of their categories)"""
DIALOGS_FILE = "dialogs.json"
"""written by `gvdn.experiments.dialog_record` at the end of a run of a method that talks"""


def run_name(method: str, house: str, seed: int) -> str:
    """A run directory's name: ``<method>__<house>__<seed>``, a long house list shortened
    (`gvdn.world.house_sets.houses_label`: 61 scan ids do not fit a file name)."""
    return f"{method}__{houses_label(house)}__{seed}"
