"""``gvdn reproduce``: run the paper's grid (or a quick one), then draw the figures and RESULTS.md.

Options: `gvdn.cli.parsers.reproduce_args`.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from gvdn.benchmark.baselines import write_baselines
from gvdn.cli.common import seed_text
from gvdn.errors import ConfigError
from gvdn.experiments.cross_house import (
    BASELINES_FILE,
    DEFAULT_FILE,
    EXPERIMENT,
    EXPERIMENT_FILE,
    UNSEEN_FILE,
    load_spec,
    write_unseen,
)
from gvdn.experiments.grid import (
    GridSpec,
    check_backend,
    check_houses,
    default_workers,
    paper_grid,
    plan_grid,
    quick_grid,
    run_grid,
)
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit
from gvdn.reporting.report import draw, load_runs, read_invocations


def run(args: argparse.Namespace) -> int:
    """Run the grid, plot, report."""
    if args.address and args.backend != "ray":
        raise ConfigError("--address needs --backend ray")
    check_backend(args.backend, args.address)
    experiment = _experiment(args)
    make = quick_grid if args.quick else paper_grid
    spec = make(
        methods=tuple(args.methods) if args.methods else None,
        houses=tuple(args.houses) if args.houses else None,
        seeds=tuple(args.seeds) if args.seeds else None,
        frames=args.frames,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        data_dir=args.data_dir,
        config_file=args.config,
        perception=args.perception,
    )
    if experiment is not None:
        spec = experiment_grid(experiment, args)
    name = experiment and "cross-house" or "reproduce"
    out = Path(args.out or (f"runs/{name}-quick" if args.quick else f"runs/{name}"))
    configs = spec.configs()
    check_houses(spec.houses, spec.data_dir)
    plan = plan_grid(configs, out)
    started_at = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    started = time.perf_counter()
    print(_header(spec, out, plan, args))
    with GridDisplay(plan, enabled=not args.no_progress) as display:
        result = run_grid(configs, out, backend=args.backend, workers=args.workers,
                          address=args.address, on_event=display, plan=plan)  # fmt: skip
    _record(out, args, spec, result, started_at)
    if experiment is not None:
        _test_unseen(out, experiment, result)
    figures = _plot_and_report(out)
    wall = time.perf_counter() - started
    counts = result.counts()
    print(f"grid done in {wall / 60:.1f} min: {counts['trained']} trained, {counts['skipped']} skipped, "
          f"{counts['failed']} failed; {out / 'RESULTS.md'}, {len(figures)} figures in {out / 'figures'}")  # fmt: skip
    for o in result.failed:
        print(f"failed: {o.name}: {o.error}", file=sys.stderr)
    return 1 if result.failed else 0


def _experiment(args: argparse.Namespace) -> Any:
    """The cross-house spec of ``--experiment`` (None for the paper's grid)."""
    if args.experiment is None:
        return None
    if args.experiment == EXPERIMENT:
        path = DEFAULT_FILE
    elif args.experiment.endswith(".toml"):
        path = Path(args.experiment)
    else:
        raise ConfigError(f"unknown experiment {args.experiment!r}: use cross-house or a .toml file")
    for flag in ("methods", "houses", "config"):
        if getattr(args, flag):
            raise ConfigError(f"--{flag} is set by the experiment's file ({path}); edit it there")
    return load_spec(path, quick=args.quick)


def experiment_grid(experiment: Any, args: argparse.Namespace) -> Any:
    """The grid of a cross-house experiment: every method and seed on the train houses."""
    seeds = tuple(args.seeds) if args.seeds else tuple(range(experiment.seeds))
    return GridSpec(methods=experiment.methods, houses=(experiment.house,), seeds=seeds,
                    frames=args.frames or experiment.frames,
                    eval_every=args.eval_every or experiment.eval_every,
                    eval_episodes=args.eval_episodes or experiment.eval_episodes,
                    data_dir=args.data_dir, config_file=experiment.config or None)  # fmt: skip


def _test_unseen(out: Path, experiment: Any, result: Any) -> None:
    """Write experiment.json and each complete run's unseen.json (the test on val houses)."""
    atomic_write_text(out / EXPERIMENT_FILE, json.dumps({"experiment": EXPERIMENT, **experiment.as_dict()}, indent=1) + "\n")
    if not (out / BASELINES_FILE).exists():  # the scripted rows of the report, on the same episodes
        write_baselines(out, experiment, seeds=experiment.seeds)
    for o in result.outcomes:
        run = Path(o.run_dir)
        if o.status != "failed" and not (run / UNSEEN_FILE).exists():
            record = write_unseen(run, experiment.eval_houses, experiment.unseen_episodes)
            print(f"{o.method} seed {o.seed}: success on the unseen houses {record['success_rate']:.2f}")


def _header(spec: Any, out: Path, plan: Any, args: argparse.Namespace) -> str:
    resumed = sum(1 for job in plan.jobs if job.frames_done > 0)
    skipped = sum(1 for o in plan.finished if o.status == "skipped")
    where = args.address or "local"
    workers = f"{args.workers or default_workers()} workers"
    backend = f"ray ({where})" if args.address else f"{args.backend} ({workers})"
    houses = sorted(set(spec.houses))
    sizes = sorted({h.count(",") + 1 for h in houses})
    sets = ("houses" if sizes == [1] else  # a multi-house run's house is "A,B,C"
            f"house set{'s' if len(houses) > 1 else ''} of {'/'.join(map(str, sizes))} houses")  # fmt: skip
    return (f"gvdn reproduce: {spec.size} runs ({len(set(spec.methods))} methods × {len(houses)} "
            f"{sets} × {len(set(spec.seeds))} seeds) × {spec.frames:,} frames into {out}; "
            f"{skipped} complete, {resumed} to resume, {len(plan.jobs) - resumed} new; backend {backend}")  # fmt: skip


def _record(out: Path, args: argparse.Namespace, spec: Any, result: Any, started_at: str) -> None:
    """Append this invocation (command line, wall time, grid, machine) to OUT/reproduce.json."""
    entry = {
        "command": command_line(args),
        "commit": source_commit(),
        "started": started_at,
        "wall_seconds": round(result.wall_seconds, 1),
        "backend": result.backend,
        "address": args.address,
        "workers": result.workers,
        "grid": {"methods": list(spec.methods), "houses": list(spec.houses), "seeds": list(spec.seeds),
                 "frames": spec.frames, "eval_every": spec.eval_every, "eval_episodes": spec.eval_episodes},
        "runs": result.counts(),
        "failed": {o.name: o.error for o in result.failed},
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "torch": torch.__version__, "cpus": _cpus()},
    }  # fmt: skip
    history = read_invocations(out) + [entry]
    atomic_write_text(out / "reproduce.json", json.dumps({"invocations": history}, indent=2) + "\n")


def command_line(args: argparse.Namespace) -> str:
    """The invocation rebuilt from the parsed options (right however the CLI was called)."""
    parts = ["gvdn", "reproduce"]
    if args.quick:
        parts.append("--quick")
    for flag in ("experiment", "out", "methods", "houses", "seeds", "frames", "eval_every", "eval_episodes", "config",
                 "backend", "address", "workers", "data_dir"):  # fmt: skip
        value = getattr(args, flag)
        if value is None or (flag == "backend" and value == "local"):
            continue
        if flag == "seeds":
            value = seed_text(value)
        values = value if isinstance(value, list) else [value]
        parts += ["--" + flag.replace("_", "-"), *(shlex.quote(str(v)) for v in values)]
    if args.no_progress:
        parts.append("--no-progress")
    return " ".join(parts)


def _cpus() -> int:
    return default_workers()


def _plot_and_report(out: Path) -> list[Path]:
    if not load_runs(out):
        print(f"no run of {out} has metrics yet: no figures, no report", file=sys.stderr)
        return []
    return draw([out], out)


class GridDisplay:
    """One tqdm bar for the whole grid (frames, frames/s, ETA, runs done) and a line per run."""

    def __init__(self, plan: Any, enabled: bool = True) -> None:
        self.plan = plan
        self.enabled = enabled
        self.frames = {job.name: job.frames_done for job in plan.jobs}
        self.budget = {job.name: job.config.frames for job in plan.jobs}
        self.total_runs = len(plan.names)
        self.finished = 0
        self.bar: Any = None

    def __enter__(self) -> GridDisplay:
        if self.enabled:
            self.bar = tqdm(total=self.plan.total_frames, initial=self.plan.frames_done, unit="frame",
                            unit_scale=True, mininterval=0.5, file=sys.stderr, dynamic_ncols=True,
                            smoothing=0.05)  # fmt: skip
            self._describe()
        return self

    def _describe(self) -> None:
        if self.bar is not None:
            self.bar.set_description(f"runs {self.finished}/{self.total_runs}", refresh=False)

    def __call__(self, event: Any) -> None:
        """Take a `GridEvent`."""
        if event.kind == "progress":
            self._advance(event.name, event.frames)
            return
        o = event.outcome
        if o.status == "trained":
            self._advance(o.name, self.budget.get(o.name, o.frames))
        self.finished += 1
        self._describe()
        self._line(_run_line(o, self.finished, self.total_runs))

    def _advance(self, name: str, frames: int) -> None:
        before = self.frames.get(name, 0)
        if frames > before:
            self.frames[name] = frames
            if self.bar is not None:
                self.bar.update(frames - before)

    def _line(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=sys.stdout)
        else:
            print(text, flush=True)

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()


def _run_line(o: Any, i: int, n: int) -> str:
    head = f"[{i}/{n}] {o.method} {o.house} seed {o.seed}:"
    if o.status == "failed":
        return f"{head} FAILED ({o.error}); see {o.run_dir}"
    success = "—" if o.success_rate != o.success_rate else f"{o.success_rate:.2f}"
    if o.status == "skipped":
        return f"{head} complete already (final success rate {success})"
    return f"{head} final success rate {success}, {o.wall_seconds:.0f} s"
