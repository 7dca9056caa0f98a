"""Typed experiment configuration, loadable from and savable to TOML.

One `ExperimentConfig` describes a run (method × house × seed). Every field has a docstring
naming its source: a paper section, or "our choice" with the reason. `method_config` gives
the defaults of each of the six methods; a TOML file (``gvdn train --config FILE``) and
command-line flags override them; the resolved config is saved as ``config.toml`` in the run.
"""

from __future__ import annotations

import re
import tomllib
import types
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import tomli_w

from gvdn.agents.dialog_dqn import DialogDQNConfig
from gvdn.agents.hyperparameters import A2CConfig, DQNConfig
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.rule_policy import RuleDialogPolicy, TriggerConfig
from gvdn.dialog.session import DialogRewards
from gvdn.envs.rewards import NavigationRewards
from gvdn.errors import FLOAT32_MAX, ConfigError, DataError, FieldError, check_ranges
from gvdn.experiments.methods import MethodSpec, method_spec
from gvdn.world.features import DEFAULT_VISUAL
from gvdn.world.files import CONFIG_LIMIT, decode, parse_toml, read_limited
from gvdn.world.navigation import ACTION_NOISE
from gvdn.world.perception import DEFAULT_PERCEPTION, Perception, make_perception
from gvdn.world.task import MAX_START_DISTANCE, MAX_STEPS

MAX_SEED = 2**63 - 1
"""seeds are TOML integers (signed 64-bit); a negative one seeds nothing (numpy refuses it)"""
PAPER_FRAMES = 1_750_000
"""the paper's training budget per run (Fig. 2's 1.75 M frames), `ExperimentConfig.frames`'s default"""
MAX_FRAMES = 10**12
"""a bound on frames and eval_every, far above any run (the paper's: 1.75 M), so the saved
config.toml stays a valid TOML integer and a typo fails at once"""
MAX_EVAL_EPISODES = 100_000
"""a bound on episodes per evaluation, checked before the episodes are drawn (the paper: 100)"""
MAX_N_ENVS = 1024
"""a bound on robots stepped together, checked before their environments are built (default 10)"""
MAX_STEPS_BOUND = 10_000
"""a bound on ``task.max_steps`` and ``max_start_distance`` (the paper: 50 and 15), checked
before episode arrays are sized by them"""
HOUSE_NAME = re.compile(r"[A-Za-z0-9._-]{1,128}")
"""one house of ``house``: a name, scan id or set (they go into run names and folders)"""
VARIANT = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
"""a variant's name: it goes into folder names, run names and reports, so 1 … 64 letters,
digits, ``.``, ``_`` and ``-`` (no path separator, newline, ``|`` nor markup)"""


def check_variant(value: object) -> None:
    """Refuse a ``variant`` that is not empty nor a `VARIANT` name (too long, a ``/``, ``|``,
    a newline, ``<script>``...), naming the field and the rule.

    Raises:
        FieldError: naming ``variant``.
    """
    if value != "" and not (isinstance(value, str) and VARIANT.fullmatch(value)):
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:39] + "…"
        raise FieldError("variant", "must be empty or 1 … 64 letters, digits, '.', '_' or '-' "
                         f"starting with a letter or digit, got {shown}")  # fmt: skip


@dataclass(frozen=True)
class TaskConfig:
    """The navigation task (paper §3, docs/design.md §3)."""

    noise: float = ACTION_NOISE
    """probability that a locomotive action fails (paper §3)"""
    max_steps: int = MAX_STEPS
    """central steps per episode ("in < 50 steps", §3)"""
    max_start_distance: int = MAX_START_DISTANCE
    """start poses at most this many optimal actions away ("no more than 15 steps", §3)"""
    targets: tuple[str, ...] = ()
    """target categories; empty = the docs/design.md §3 rule (4 per house)"""
    visual: str = DEFAULT_VISUAL
    """visual features: scene (default: what a camera would show, from the perception and the
    house geometry, the same size in every house; docs/perception.md has the measurement that
    chose it), semantic (the default before, with a per-view random code), scene:no-appearance
    or resnet-tsv[:PATH]"""
    perception: Perception = DEFAULT_PERCEPTION
    """what the robot sees, the same for features and dialogs (docs/design.md §4a): mode line-of-sight
    (default) or annotated (REVERIE's boxes only, the behaviour before docs/design.md §4a), with the
    line-of-sight range_m (8), min_box_px (8) and default_extent_m (0.5)"""

    def __post_init__(self) -> None:
        check_ranges(self, noise="[0, 1]", max_steps=f"[1, {MAX_STEPS_BOUND}]",
                     max_start_distance=f"[1, {MAX_STEPS_BOUND}]")  # fmt: skip
        if not all(isinstance(t, str) and t for t in self.targets):
            raise FieldError("targets", f"must be category names, got {list(self.targets)!r}")
        if len(set(self.targets)) != len(self.targets):
            raise FieldError("targets", f"must name each category once, got {list(self.targets)!r}")


@dataclass(frozen=True)
class ExperimentConfig:
    """A run: one method × one house × one seed (paper §3.3, docs/design.md §7)."""

    method: str = "gvdn-a"
    """nav-dqn, nav-a2c, nav-rbd-dqn, nav-rbd-a2c, gvdn-d or gvdn-a (paper §3.2), or one of
    them with our extensions (``gvdn-a+memory``: `gvdn.experiments.methods.method_spec`)"""
    house: str = "house-I"
    """house-I, house-II, a scan id, procedural-<seed>, a named set (r2r-train, r2r-val-unseen,
    r2r-test: `gvdn.world.house_sets`), or several of these joined by commas"""
    seed: int = 0
    """seeds every random choice of the run"""
    variant: str = ""
    """the name of a configuration that departs from the paper's (a named file under
    configs/, e.g. ``tcbot-dialog``); reports show its runs as a condition of their own, labelled
    as ours. Empty: the paper's settings (and our documented defaults where it is silent)"""
    frames: int = PAPER_FRAMES
    """navigation frames = central environment steps ("1,750,000 navigation frames", §3.3)"""
    eval_every: int = 5000
    """frames between evaluations ("after every 5000 training frames", §3.3)"""
    eval_episodes: int = 100
    """evaluation episodes ("interact with the 3D environment 100 times", §3.3)"""
    eval_seed: int = 20240
    """seed of the fixed (target, start) evaluation set and its action noise (our choice: the
    same set for every method and seed of a house, so curves compare like with like)"""
    n_envs: int = 10
    """robots stepped in lockstep during training (our choice: batched acting for speed;
    every robot runs Algorithm 1, all share the buffers; measured: docs/agents.md)"""
    data_dir: str = ""
    """data directory; empty = --data-dir / $GVDN_DATA_DIR / cache"""
    task: TaskConfig = field(default_factory=TaskConfig)
    rewards: NavigationRewards = field(default_factory=NavigationRewards)
    dqn: DQNConfig = field(default_factory=DQNConfig)
    """the central DQN (paper A.2)"""
    a2c: A2CConfig = field(default_factory=A2CConfig)
    """the central A2C (paper A.2)"""
    dialog_dqn: DialogDQNConfig = field(default_factory=DialogDQNConfig)
    """the dialog DQN (paper A.2: 60 units, batch 16, lr 1e-4, target every 200 dialogs);
    it is updated on its own period, every ``update_every_episodes`` (20) navigation episodes
    (Algorithm 1 updates both agents at the end of navigation episodes), with
    ``steps_per_frame`` minibatch steps per dialog turn collected since (our choice: 0.5),
    at most ``max_gradient_steps`` (20); it explores by its own ``eps_*`` schedule. TC-Bot's
    warm start and replay refresh are its options (``warm_start_dialogs``,
    ``refresh_every_dialogs``: off by default; docs/dialog.md §10)"""
    dialog_rewards: DialogRewards = field(default_factory=DialogRewards)
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    trigger: TriggerConfig = field(default_factory=TriggerConfig)
    """when the RBD baselines ask (docs/design.md §5)"""
    rule_dialog: RuleDialogPolicy = field(default_factory=RuleDialogPolicy)
    """what the RBD baselines say (docs/design.md §5)"""

    def __post_init__(self) -> None:
        method_spec(self.method)  # an unknown method names the methods
        check_variant(self.variant)
        seeds = f"[0, {MAX_SEED}]"
        check_ranges(self, seed=seeds, eval_seed=seeds, frames=f"[1, {MAX_FRAMES}]",
                     eval_every=f"[1, {MAX_FRAMES}]", eval_episodes=f"[1, {MAX_EVAL_EPISODES}]",
                     n_envs=f"[1, {MAX_N_ENVS}]")  # fmt: skip
        for key, value in flat(to_dict(self)).items():  # fields without a range of their own too
            if isinstance(value, float) and not abs(value) <= FLOAT32_MAX:
                raise FieldError(key, f"must be a finite number within float32's range "
                                 f"(±{FLOAT32_MAX:.4g}), got {value!r}")  # fmt: skip
        if not all(HOUSE_NAME.fullmatch(h) for h in self.house.split(",")):
            shown = repr(self.house) if len(self.house) <= 60 else repr(self.house[:59]) + "…"
            raise FieldError("house", "must be house names joined by commas, each of letters, "
                             f"digits, '.', '_' and '-' (no spaces), got {shown}")  # fmt: skip
        if self.frames % self.n_envs:  # every step adds n_envs frames: 201 with 2 would train 202
            raise ConfigError(f"frames ({self.frames}) must be a multiple of n_envs ({self.n_envs})")
        if self.eval_every % self.n_envs:
            raise ConfigError(
                f"eval_every ({self.eval_every}) must be a multiple of n_envs ({self.n_envs})"
            )

    @property
    def spec(self) -> MethodSpec:
        """The method's central agent and dialog kind."""
        return method_spec(self.method)


def method_config(method: str, **overrides: Any) -> ExperimentConfig:
    """The default configuration of a method, with top-level fields overridden."""
    return ExperimentConfig(method=method, **overrides)


# -- TOML ---------------------------------------------------------------------------------


def to_dict(config: Any) -> dict[str, Any]:
    """A nested dict of a (nested) dataclass; tuples become lists."""
    out: dict[str, Any] = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            out[f.name] = to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


RENAMED_FIELDS = {"trigger.again_after_success": "again_after_help"}
"""old dotted names still read from saved configs (the published runs' config.toml) → the
field's name today; the trigger's ask-again stopped reading the dialog's true success when it
was renamed (docs/design.md §17)"""


def from_dict(cls: type, data: dict[str, Any], where: str = "") -> Any:
    """Build a (nested) dataclass from a dict; unknown keys and wrong types are ConfigErrors."""
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{where}{key}"
        if name in RENAMED_FIELDS:
            key = RENAMED_FIELDS[name]
        if key not in known:
            raise ConfigError(f"unknown config field {name!r}")
        kwargs[key] = _coerce(hints[key], value, name)
    try:
        return cls(**kwargs)
    except FieldError as exc:  # the field's own check names it; the dotted path goes before
        raise FieldError(f"{where}{exc.key}", exc.problem) from None
    except TypeError as exc:
        raise ConfigError(f"bad config for {where or cls.__name__}: {exc}") from None


def _coerce(hint: Any, value: Any, name: str) -> Any:
    if is_dataclass(hint) and isinstance(hint, type):
        if not isinstance(value, dict):
            raise ConfigError(f"config field {name!r} must be a table")
        return from_dict(hint, value, f"{name}.")
    origin = typing.get_origin(hint)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"config field {name!r} must be a list")
        return tuple(value)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        return _coerce(options[0], value, name) if value is not None else None
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if hint in (int, float, str, bool) and not (
        isinstance(value, hint) and not (hint is int and isinstance(value, bool))
    ):
        raise ConfigError(f"config field {name!r} must be {hint.__name__}, got {value!r}")
    return value


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge ``extra`` into ``base`` (new dict)."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def read_toml(path: str | Path, missing: str = "") -> dict[str, Any]:
    """A TOML file's contents; a missing or malformed file is a one-line ConfigError naming it
    (``missing`` is added to the message of a missing one)."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise ConfigError(f"{path}: file not found{missing}")
    try:
        text = decode(path, read_limited(path, CONFIG_LIMIT, "TOML config"), "TOML config")
        return parse_toml(path, text)
    except DataError as exc:
        raise ConfigError(str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML ({exc})") from None


def load_config(path: str | Path, **overrides: Any) -> ExperimentConfig:
    """Read a TOML config over the defaults of its method; ``overrides`` win (None ignored)."""
    data = read_toml(path)
    data = merge(data, {k: v for k, v in overrides.items() if v is not None})
    method = data.get("method", ExperimentConfig.method)
    base = to_dict(method_config(method))
    return from_dict(ExperimentConfig, merge(base, migrate(data)))


def perception_override(name: str | None) -> dict[str, Any] | None:
    """The ``task`` override of a ``--perception NAME`` option (None when not given): the
    mode only, so a config file's line-of-sight parameters stay.

    Raises:
        ConfigError: the name is not a perception mode.
    """
    if name is None:
        return None
    return {"perception": {"mode": make_perception(name).mode}}


def build_config(config_file: str | Path | None = None, **overrides: Any) -> ExperimentConfig:
    """A config from an optional TOML file and top-level overrides (None = not given)."""
    if config_file is not None:
        return load_config(config_file, **overrides)
    given = {k: v for k, v in overrides.items() if v is not None}
    return from_dict(ExperimentConfig, merge(to_dict(ExperimentConfig()), given))


def read_config(path: str | Path) -> ExperimentConfig:
    """A run directory's saved ``config.toml`` (as written by `dumps_toml`; old layouts
    migrated); a missing or malformed file is a ConfigError naming it."""
    return saved_config(migrate(read_toml(path)))


def saved_config(data: dict[str, Any]) -> ExperimentConfig:
    """The config of a run directory's ``config.toml``. Runs written before perception was
    configurable saw REVERIE's boxes only: a saved ``[task]`` without ``perception`` is read
    as ``annotated``; runs before the dialog vocabulary's objects rule could say every label: a
    saved ``[operator]`` without ``vocabulary`` is read as ``reverie`` (a user's config file
    without them gets the defaults instead)."""
    task = data.get("task")
    if isinstance(task, dict) and "perception" not in task:
        data = merge(data, {"task": {"perception": {"mode": "annotated"}}})
    if "vocabulary" not in data.get("operator", {}):  # runs before the objects rule said every label
        data = merge(data, {"operator": {"vocabulary": "reverie"}})
    return from_dict(ExperimentConfig, data)


def flat(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested dict's leaves by dotted key (``task.perception.mode``)."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def config_differences(saved: ExperimentConfig, given: ExperimentConfig) -> list[str]:
    """Each key in which two configs differ, with both values: ``task.house: house-I (saved)
    vs house-II (given)``; where the data lives (``data_dir``) is not part of the experiment."""

    a, b = flat(to_dict(saved)), flat(to_dict(given))
    return [f"{k}: {a.get(k)!r} (saved) vs {b.get(k)!r} (given)"
            for k in sorted(set(a) | set(b)) if k != "data_dir" and a.get(k) != b.get(k)]  # fmt: skip


def dumps_toml(config: ExperimentConfig) -> str:
    """The config as TOML (tomli-w; None values are left out, as TOML has no null)."""
    data = _without_none(to_dict(config))
    text = tomli_w.dumps(data)
    if tomllib.loads(text) != data:  # never write a config.toml that does not read back
        raise ConfigError("the config does not survive a TOML round trip (a non-finite number?)")
    return text


def _without_none(data: dict[str, Any]) -> dict[str, Any]:
    return {
        k: _without_none(v) if isinstance(v, dict) else v for k, v in data.items() if v is not None
    }


def migrate(data: dict[str, Any]) -> dict[str, Any]:
    """A saved config of version 0.1 in today's layout: its ``[dialog_learning]`` table (the
    dialog DQN's exploration, which was applied instead of ``dialog_dqn.eps_*``) becomes the
    dialog DQN's own ``eps_*`` fields, so an old run reloads with what it trained with."""
    if "dialog_learning" not in data:
        return data
    data = dict(data)
    old = data.pop("dialog_learning")
    data["dialog_dqn"] = merge(data.get("dialog_dqn", {}), old)
    return data


__all__ = [
    "ExperimentConfig",
    "TaskConfig",
    "build_config",
    "dumps_toml",
    "from_dict",
    "load_config",
    "method_config",
    "perception_override",
    "read_config",
    "saved_config",
    "to_dict",
]


def same_group(configs: Sequence[ExperimentConfig]) -> None:
    """Configs of one group must differ in their seed only."""
    if not configs:
        raise ConfigError("a seed group needs at least one seed")
    base = replace(configs[0], seed=0, data_dir="")
    for c in configs[1:]:
        if replace(c, seed=0, data_dir="") != base:
            raise ConfigError("the runs of a seed group must share everything but their seed")
    seeds = [c.seed for c in configs]
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"a seed group has each seed once, got {seeds}")
