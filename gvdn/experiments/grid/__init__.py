"""The experiment grid of `gvdn reproduce`: methods × houses × seeds, run locally or on Ray.

Each run trains into ``OUT/<method>__<house>__<seed>/``. The seeds of a (method, house) cell
train together as one seed group (docs/design.md §11; `gvdn.experiments.runner.train_group`), which
skips complete runs and resumes interrupted ones from their last checkpoint. A run is a
deterministic function of its config, so which backend ran it (a local process pool or a Ray
task) does not change a single number of its metrics.csv.

Progress needs no messages: the driver polls the unfinished runs' ``metrics.csv`` (rewritten at
every evaluation) twice a second, so a dying worker cannot take the progress display with it
and nothing but files connects driver and workers. A run that raises is reported (its
traceback goes to ``<run dir>/error.txt``) and the grid goes on; a worker process that dies
(killed, out of memory) is replaced and its run resumed from its checkpoint, once: the runs it
was training are the ones whose ``running`` marker it left behind.

One job per module, each using only the ones above it:

* `spec` — which runs make up a grid (`GridSpec`, `paper_grid`, `quick_grid`) and the checks
  of its methods and houses;
* `plan` — what a grid directory has left to do (`plan_grid`, `same_experiment`, the seed
  groups) and how each run ended (`RunOutcome`, `GridResult`, `GridEvent`);
* `worker` — the worker side of both backends: `run_group` and the files it leaves;
* `poller` — the driver's progress events, read from the runs' metrics.csv;
* `local_backend` — the spawn-context process pool, rebuilt when a worker dies;
* `ray_backend` — one Ray task per seed group, its result files sent back;
* `run` — `check_backend` and `run_grid`, the entry point that picks the backend.

Everything callers use is re-exported here: ``from gvdn.experiments.grid import run_grid``,
each name loaded from its module on first use (PEP 562), so that the command line's parser can
read `spec`'s figures without loading the runner. No module of the grid imports torch at the
top: spawned workers set their thread limits first.
"""

import importlib
from typing import Any

_MODULES = {
    "DependencyNotInstalled": "gvdn.errors",
    **dict.fromkeys(("EventCallback", "GridEvent", "GridPlan", "GridResult", "RunOutcome", "config_run_name",
                     "group_jobs", "plan_grid", "same_experiment"), "gvdn.experiments.grid.plan"),
    "POLL_INTERVAL_S": "gvdn.experiments.grid.poller",
    "import_ray": "gvdn.experiments.grid.ray_backend",
    **dict.fromkeys(("check_backend", "default_workers", "run_grid"), "gvdn.experiments.grid.run"),
    **dict.fromkeys(("BACKENDS", "PAPER_FRAMES", "PAPER_HOUSES", "PAPER_SEEDS", "QUICK_EVAL_EPISODES",
                     "QUICK_EVAL_EVERY", "QUICK_FRAMES", "QUICK_SEEDS", "GridSpec", "check_houses",
                     "paper_grid", "quick_grid"), "gvdn.experiments.grid.spec"),
    **dict.fromkeys(("COLLECTED_FILES", "ERROR_FILE", "MAX_CRASHES", "RUNNING_FILE", "run_group"),
                    "gvdn.experiments.grid.worker"),
}  # fmt: skip
"""each re-exported name → the module that owns it"""


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return getattr(importlib.import_module(_MODULES[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BACKENDS",
    "COLLECTED_FILES",
    "ERROR_FILE",
    "MAX_CRASHES",
    "PAPER_FRAMES",
    "PAPER_HOUSES",
    "PAPER_SEEDS",
    "POLL_INTERVAL_S",
    "QUICK_EVAL_EPISODES",
    "QUICK_EVAL_EVERY",
    "QUICK_FRAMES",
    "QUICK_SEEDS",
    "RUNNING_FILE",
    "DependencyNotInstalled",
    "EventCallback",
    "GridEvent",
    "GridPlan",
    "GridResult",
    "GridSpec",
    "RunOutcome",
    "check_backend",
    "check_houses",
    "default_workers",
    "group_jobs",
    "import_ray",
    "paper_grid",
    "plan_grid",
    "quick_grid",
    "run_grid",
    "run_group",
    "config_run_name",
    "same_experiment",
]
