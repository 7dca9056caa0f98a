"""Run directories: training a run or a seed group to its budget, checkpoints and resume.

A run directory holds ``config.toml`` (the resolved config), ``metrics.csv`` (one row per
evaluation, rewritten atomically), ``checkpoint.pt`` (everything needed to continue: networks,
optimizers, replay buffers, RNG states, robots' episodes, counters and the metrics so far) and
``done`` once the run is complete, with ``policy.pt`` (the final networks alone,
`gvdn.experiments.policies`), and ``vocabulary.json`` (its houses and the dialog
vocabulary, the union of their categories; docs/design.md §9) and, for methods that talk,
``dialogs.json`` (the final greedy dialog from every viewpoint, `dialog_record`). Running the same command again resumes from the
checkpoint and produces the same numbers as an uninterrupted run: every random draw comes from
generators seeded by the config and saved in checkpoints.

A seed group (`train_group`) keeps one such directory per seed. Its checkpoints are committed
in two phases, so that a group killed at any moment resumes with all its seeds at the same
frame: every seed's checkpoint is first written (atomically) as ``checkpoint.pt.pending``, and
only when all are written are they renamed over ``checkpoint.pt``. On resume, pending files
whose group finished the first phase are renamed (the rename phase was cut short), others are
deleted (the write phase was). Seeds found at different frames all the same (for example a
group that gained seeds) are trained as separate groups, one per frame count.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gvdn.errors import CheckpointError, ConfigError, DivergedError, GvdnError, first_line
from gvdn.experiments.config import ExperimentConfig, config_differences, dumps_toml, read_config
from gvdn.experiments.dialog_record import DIALOGS_FILE, dialog_record
from gvdn.experiments.identity import check_resume
from gvdn.experiments.layout import (  # the run directory's names, once
    CHECKPOINT_FILE,
    CONFIG_FILE,
    DONE_FILE,
    METRICS_FILE,
    PENDING_FILE,
    VOCABULARY_FILE,
)
from gvdn.experiments.locks import directory_locks
from gvdn.experiments.metrics import METRIC_COLUMNS
from gvdn.experiments.policies import POLICY_FILE, write_policy
from gvdn.experiments.storage import (
    atomic_write_text,
    load_torch,
    non_finite,
    read_csv,
    remove_stale_temporaries,
    save_torch,
    write_csv,
)
from gvdn.experiments.tensorboard import TensorBoardLog
from gvdn.experiments.training import GroupTrainer
from gvdn.provenance import with_commit
from gvdn.world.files import SMALL_JSON_LIMIT, parse_json, read_limited

log = logging.getLogger(__name__)

RUN_FILES = (CONFIG_FILE, METRICS_FILE, PENDING_FILE, CHECKPOINT_FILE, DONE_FILE, VOCABULARY_FILE,
             DIALOGS_FILE, POLICY_FILE)  # fmt: skip
"""the files a run writes atomically (their temporaries: ``.<name>.<random>.tmp``)"""

ProgressCallback = Callable[[int, dict[str, Any] | None], None]
"""``progress(frames, row_or_None)``: frames of each seed so far; the first seed's new row"""


def prepare_run_dir(config: ExperimentConfig, out: Path) -> bool:
    """Create the run directory with its config, or check that an existing one matches;
    return whether this call started the directory (wrote its config).

    Raises:
        ConfigError: the directory holds another config; the message names every differing
            key with the saved and the given value.
    """
    make_run_dir(out)
    path = out / CONFIG_FILE
    if path.exists():
        saved = read_config(path)
        # where the data lives is not part of the experiment: a resume may point elsewhere
        if replace(saved, data_dir="") == replace(config, data_dir=""):
            return False
        if replace(saved, data_dir="", frames=config.frames) != replace(config, data_dir=""):
            keys = "; ".join(config_differences(saved, config))
            raise ConfigError(
                f"{out} holds a run with a different config ({keys}); use another --out or delete it"
            )
        trained = trained_frames(out)  # only the budget differs: it may move, never below what is trained
        if config.frames < trained:
            raise ConfigError(f"{out} has trained {trained:,} frames already: a budget of {config.frames:,} "
                              f"would undo them; give --frames {trained} or more, or another --out")  # fmt: skip
        atomic_write_text(path, dumps_toml(replace(saved, frames=config.frames)))
        log.info("%s: frame budget %d -> %d", out, saved.frames, config.frames)
        return False
    atomic_write_text(path, dumps_toml(config))
    return True


def trained_frames(out: Path) -> int:
    """The frames a run directory has trained: its ``done`` file's, else its last metrics row's
    (written with each checkpoint), else 0."""
    done = out / DONE_FILE
    if done.exists():
        return int(done.read_text(encoding="utf-8").split()[0])
    rows = read_csv(out / METRICS_FILE) if (out / METRICS_FILE).exists() else []
    return int(rows[-1]["frames"]) if rows else 0


def abandon_unstarted(dirs: Sequence[Path]) -> None:
    """Undo a start that failed before training began: remove the config.toml of each run
    directory that holds no metrics and no checkpoint yet (and its empty TensorBoard folder),
    and the directory itself when that leaves it empty. A corrected command then starts afresh
    instead of being refused as a config mismatch."""
    for d in dirs:
        if (d / METRICS_FILE).exists() or (d / CHECKPOINT_FILE).exists():
            continue
        (d / CONFIG_FILE).unlink(missing_ok=True)
        board = d / "tensorboard"
        if board.is_dir() and not any(board.rglob("*.tfevents*")):
            shutil.rmtree(board, ignore_errors=True)
        try:
            d.rmdir()
        except OSError:  # not empty (another file of the user's) or gone
            pass


def make_run_dir(out: Path) -> None:
    """mkdir -p, with a one-line error for a file in the way, /proc or a read-only disk."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = "a file is in the way" if isinstance(exc, FileExistsError) else exc.strerror
        raise ConfigError(f"{out}: cannot create the run directory ({reason})") from None


def train(
    config: ExperimentConfig,
    out: str | Path,
    *,
    progress: ProgressCallback | None = None,
    stop_after_evals: int | None = None,
    tensorboard: bool = True,
    announce: Callable[[str], None] | None = None,
) -> Path:
    """Train (or resume) one run into ``out``; return the run directory."""
    [run] = train_group([config], [out], progress=progress, stop_after_evals=stop_after_evals,
                        tensorboard=tensorboard, announce=announce)  # fmt: skip
    return run


def train_group(
    configs: Sequence[ExperimentConfig],
    outs: Sequence[str | Path],
    *,
    progress: ProgressCallback | None = None,
    stop_after_evals: int | None = None,
    tensorboard: bool = True,
    announce: Callable[[str], None] | None = None,
) -> list[Path]:
    """Train (or resume) the runs of a seed group, one directory per seed; return them.

    Args:
        configs: the runs, identical but for their seed.
        outs: their directories; existing checkpoints there are resumed, complete runs skipped.
        progress: called as ``progress(frames, row_or_None)`` after every step.
        stop_after_evals: stop after this many new evaluations (tests of resume).
        tensorboard: also log the rows to ``<run>/tensorboard`` when tensorboard is installed.
        announce: called with a line for each run resumed or continued from a checkpoint
            ("resuming run X from N frames") and each run found complete (`gvdn train` prints them).
    """
    dirs = [Path(o) for o in outs]
    if len(dirs) != len(configs):
        raise ConfigError("a seed group needs one run directory per seed")
    for d in dirs:  # the lock directory must exist; a file in the way is one line
        make_run_dir(d)
    with directory_locks(dirs, "training"):  # held until every seed is trained or stopped
        return _train_group(configs, dirs, progress, stop_after_evals, tensorboard, announce)


def _train_group(
    configs: Sequence[ExperimentConfig],
    dirs: list[Path],
    progress: ProgressCallback | None,
    stop_after_evals: int | None,
    tensorboard: bool,
    announce: Callable[[str], None] | None = None,
) -> list[Path]:
    """`train_group` once its directories are locked. A finished run whose budget has grown
    (`prepare_run_dir` wrote the new one) loses its ``done`` and continues from its checkpoint:
    its rows stay, and training appends rows up to the new budget (docs/agents.md)."""
    for config, out in zip(configs, dirs, strict=True):
        prepare_run_dir(config, out)
    todo, grown = [], set()
    for c, d in zip(configs, dirs, strict=True):
        if (d / DONE_FILE).exists():
            if trained_frames(d) >= c.frames:
                _say(announce, f"run {d} is complete at {trained_frames(d):,} frames "
                               "(--frames above that continues it)")  # fmt: skip
                continue
            grown.add(d)  # a finished run given a larger budget: it continues
        todo.append((c, d))
    for _, d in todo:
        if (d / POLICY_FILE).exists() and not (d / CHECKPOINT_FILE).exists():
            raise ConfigError(f"{d} holds a published policy, not a checkpoint: training cannot "
                              "resume from it (train into another --out)")  # fmt: skip
    if not todo:
        return dirs
    for d in grown:  # its checkpoint is at the old budget's last frame; the run is no longer complete
        (d / DONE_FILE).unlink()
    for _, d in todo:  # a run killed while writing a file left its temporary copy
        for tmp in remove_stale_temporaries(d, RUN_FILES):
            log.info("removed %s (left by a killed run)", tmp)
    recover_pending([d for _, d in todo])
    states = [_load_state(d, c) for c, d in todo]
    for (c, d), state in zip(todo, states, strict=True):
        if state is not None:
            frames = int(state["frames"])
            _say(announce, f"continuing finished run {d} from {frames:,} frames to its new budget of {c.frames:,}"
                 if d in grown else f"resuming run {d} from {frames:,} frames (budget {c.frames:,})")  # fmt: skip
    by_frames: dict[int, list[int]] = {}
    for i, state in enumerate(states):
        by_frames.setdefault(int(state["frames"]) if state else -1, []).append(i)
    if len(by_frames) > 1:
        log.info("seeds at different frames %s: trained as separate groups", sorted(by_frames))
    for members in by_frames.values():
        part = [todo[i] for i in members]
        _train_part([c for c, _ in part], [d for _, d in part], [states[i] for i in members],
                    progress, stop_after_evals, tensorboard)  # fmt: skip
    return dirs


def _say(announce: Callable[[str], None] | None, line: str) -> None:
    log.info("%s", line)
    if announce is not None:
        announce(line)


def _train_part(
    configs: list[ExperimentConfig],
    dirs: list[Path],
    states: list[dict[str, Any] | None],
    progress: ProgressCallback | None,
    stop_after_evals: int | None,
    tensorboard: bool,
) -> None:
    trainer = GroupTrainer(configs)
    record = json.dumps({"houses": [h.name for h in trainer.houses],
                         "vocabulary": list(trainer.vocabulary)}, indent=1) + "\n"  # fmt: skip
    for d in dirs:
        _check_vocabulary(d, record)
    boards = [TensorBoardLog(d, enabled=tensorboard) for d in dirs]
    try:
        if states[0] is not None:
            restore(trainer, [s for s in states if s is not None], dirs)  # a part: all or none
            for d, rows in zip(dirs, trainer.rows, strict=True):
                write_csv(d / METRICS_FILE, METRIC_COLUMNS, rows)
            log.info("resumed %s at %d frames", ", ".join(map(str, dirs)), trainer.frames)
        else:
            _evaluate_and_save(trainer, dirs, boards)
        with np.errstate(over="ignore", invalid="ignore"):  # `check_finite` says it in one line
            if not _train_loop(trainer, dirs, boards, progress, stop_after_evals):
                return
    finally:
        for board in boards:
            board.close()
    for i, d in enumerate(dirs):
        record = dialog_record(trainer, i)
        if record is not None:
            atomic_write_text(d / DIALOGS_FILE, json.dumps(with_commit(record), indent=1) + "\n")
        write_policy(d, trainer.seed_states()[i])
        atomic_write_text(d / DONE_FILE, f"{trainer.frames}\n")


def _train_loop(
    trainer: GroupTrainer,
    dirs: list[Path],
    boards: list[TensorBoardLog],
    progress: ProgressCallback | None,
    stop_after_evals: int | None,
) -> bool:
    """Train to the frame budget, evaluating and checkpointing; False if stopped early."""
    config = trainer.config
    started = time.perf_counter() - trainer.wall_seconds
    evals = 0
    while trainer.frames < config.frames:
        trainer.train_step()
        trainer.wall_seconds = time.perf_counter() - started
        row = None
        if trainer.frames % config.eval_every == 0 or trainer.frames >= config.frames:
            row = _evaluate_and_save(trainer, dirs, boards)[0]
            evals += 1
        if progress is not None:
            progress(trainer.frames, row)
        if stop_after_evals is not None and evals >= stop_after_evals:
            return False
    return True


def _evaluate_and_save(
    trainer: GroupTrainer, dirs: list[Path], boards: list[TensorBoardLog]
) -> list[dict[str, Any]]:
    rows = trainer.record_evaluation()
    states = trainer.seed_states()
    check_finite(trainer.frames, dirs, rows, states)  # before anything of it is written
    commit_checkpoints(dirs, states)
    for d, board, seed_rows, row in zip(dirs, boards, trainer.rows, rows, strict=True):
        write_csv(d / METRICS_FILE, METRIC_COLUMNS, seed_rows)
        board.row(row)
    return rows


def check_finite(frames: int, dirs: Sequence[Path], rows: Sequence[dict[str, Any]],
                 states: Sequence[dict[str, Any]]) -> None:  # fmt: skip
    """Stop a run whose evaluation row (rewards, losses) or state (weights, optimizers, replay
    buffers) holds NaN or ±inf: it diverged, and going on would publish garbage as a result.

    Raises:
        DivergedError: naming the run, the frame and the first non-finite value.
    """
    for d, row, state in zip(dirs, rows, states, strict=True):
        where = next((f"metrics column {k}" for k, v in row.items()
                      if isinstance(v, float) and not math.isfinite(v)), None)  # fmt: skip
        where = where or non_finite(state)
        if where is not None:
            raise DivergedError(
                f"{d}: training diverged by frame {frames} ({where} is NaN or infinite); "
                "stopped without writing it: the last checkpoint is kept and no 'done' "
                "(lower the learning rate or the rewards' size)"
            )


def _check_vocabulary(run_dir: Path, record: str) -> None:
    """Record the run's houses and dialog vocabulary (docs/design.md §9), or check a resumed run's."""
    path = run_dir / VOCABULARY_FILE
    if not path.exists():
        atomic_write_text(path, record)
    elif parse_json(path, read_limited(path, SMALL_JSON_LIMIT, "vocabulary")) != json.loads(record):
        raise ConfigError(
            f"{path}: the run's houses or dialog vocabulary differ from the data's now "
            "(was the data directory changed?)"
        )


# -- checkpoints ------------------------------------------------------------------------------


def commit_checkpoints(dirs: Sequence[Path], states: Sequence[dict[str, Any]]) -> None:
    """Write every seed's checkpoint in two phases (see the module docstring)."""
    for d, state in zip(dirs, states, strict=True):
        save_torch(d / PENDING_FILE, _tensors(state))
    for d in dirs:
        os.replace(d / PENDING_FILE, d / CHECKPOINT_FILE)


def recover_pending(dirs: Sequence[Path]) -> None:
    """Finish or undo a two-phase commit that was cut short (see the module docstring)."""
    pending = [d for d in dirs if (d / PENDING_FILE).exists()]
    if not pending:
        return
    frames = {int(load_torch(d / PENDING_FILE)["frames"]) for d in pending}
    committed = [
        d for d in dirs if d not in pending and (d / CHECKPOINT_FILE).exists()
        and int(load_torch(d / CHECKPOINT_FILE)["frames"]) in frames
    ]  # fmt: skip
    complete = len(frames) == 1 and len(pending) + len(committed) == len(dirs)
    for d in pending:
        if complete:
            os.replace(d / PENDING_FILE, d / CHECKPOINT_FILE)
        else:
            (d / PENDING_FILE).unlink()
    log.info("%s %d pending checkpoints", "finished" if complete else "dropped", len(pending))


def restore(trainer: GroupTrainer, states: Sequence[dict[str, Any]], dirs: Sequence[Path]) -> None:
    """Load checkpoints into ``trainer``; one that does not fit it (other shapes, missing
    keys: another method's or a doctored file) is a `CheckpointError` naming the files."""
    try:
        trainer.load_seed_states(states)
    except GvdnError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError, AttributeError) as exc:
        files = ", ".join(str(d / CHECKPOINT_FILE) for d in dirs)
        raise CheckpointError(
            f"{files}: the checkpoint does not fit the run's config ({first_line(exc)})"
        ) from None


def _load_state(run_dir: Path, config: ExperimentConfig) -> dict[str, Any] | None:
    """The run's checkpoint (None without one), refused if it records another config than
    ``config`` (the run's config.toml)."""
    path = run_dir / CHECKPOINT_FILE
    if not path.exists():
        return None
    state = _arrays(load_torch(path))
    if isinstance(state.get("config"), dict):
        check_resume(path, state["config"], config)  # every field that changes training
    return state


def _tensors(state: Any) -> Any:
    """numpy arrays → tensors (torch.load with weights_only=True reads no numpy)."""
    if isinstance(state, dict):
        return {k: _tensors(v) for k, v in state.items()}
    if isinstance(state, list):
        return [_tensors(v) for v in state]
    if isinstance(state, np.ndarray):
        return torch.from_numpy(state.copy())
    return state


def _arrays(state: Any) -> Any:
    """The inverse of `_tensors` for everything but the agents' own tensors."""
    if isinstance(state, dict):
        return {k: (v if k == "agents" else _arrays(v)) for k, v in state.items()}
    if isinstance(state, list):
        return [_arrays(v) for v in state]
    if isinstance(state, torch.Tensor):
        return state.numpy()
    return state


# -- reading runs -------------------------------------------------------------------------------


def read_metrics(run_dir: str | Path) -> list[dict[str, str]]:
    """The rows of a run's metrics.csv."""
    path = Path(run_dir) / METRICS_FILE
    if not path.exists():
        raise ConfigError(f"{run_dir}: no {METRICS_FILE}")
    return read_csv(path)


