"""TC-Bot's training of the dialog agent, around the paper's loop: warm start and refresh.

The paper's Algorithm 2 stores every turn of every dialog the central agent starts in the
dialog agent's buffer. TC-Bot, the dialog tool the paper names, adds two things before and
between them (`gvdn.agents.dialog_dqn.DialogDQNConfig`, docs/dialog.md §10):

* **warm start**: before the first navigation frame, each seed plays ``warm_start_dialogs``
  dialogs of the RBD script from start poses drawn as its training episodes are drawn (a
  house, a target, a start pose) and stores them whole in its buffer until the next one would
  not fit. No navigation frame is spent on them and they do not pace the updates. Optionally
  ``warm_start_steps`` minibatch steps follow;
* **replay refresh**: after every ``refresh_every_dialogs`` training dialogs of a seed, a
  simulation epoch of ``refresh_dialogs`` greedy dialogs from such start poses; when its
  success rate is at least the best so far and at least ``refresh_threshold``, the seed's
  buffer is emptied and refilled with one more epoch (TC-Bot ``run_episodes``: ``>=`` for the
  refresh, ``>`` for a new best). TC-Bot also keeps every simulation epoch's dialogs; here only
  the refill is stored, so that the buffer holds the agent's own training dialogs otherwise.

`OfflineDialogs` plays such dialogs away from navigation (also the probe of every viewpoint
that `gvdn dialog --train` reports). Each seed draws from its own generators
(`gvdn.experiments.streams.dialog_streams`), so a seed's numbers do not depend on its group.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import Agent, Transitions
from gvdn.agents.dialog_dqn import DialogDQNConfig
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.dialog.batch import DialogBatch, play_lockstep
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.session import DialogRewards, misled
from gvdn.envs.rules import EpisodeRules
from gvdn.experiments.evaluation import evaluation_set
from gvdn.world.perception import Perception

CHUNK = 512
"""dialogs played in lockstep at a time"""


@dataclass
class PlayedDialogs:
    """Dialogs played offline: their turns grouped dialog by dialog, in turn order."""

    dialog: NDArray[np.int64]
    """each turn's dialog"""
    states: NDArray[np.float32]
    actions: NDArray[np.int64]
    rewards: NDArray[np.float64]
    next_states: NDArray[np.float32]
    done: NDArray[np.bool_]
    success: NDArray[np.bool_]
    """per dialog"""
    misled: NDArray[np.bool_]
    """per dialog: the operator settled on a room that is not the robot's"""

    @property
    def turns(self) -> NDArray[np.int64]:
        """Turns of each dialog."""
        return np.bincount(self.dialog, minlength=len(self.success))

    def transitions(self, seed_index: int, keep: NDArray[np.bool_] | None = None) -> Transitions:
        """The turns (those of ``keep``) as one seed's dialog-agent transitions."""
        rows = slice(None) if keep is None else keep
        n = len(self.actions[rows])
        ones = np.ones(n, dtype=bool)
        return Transitions(
            seeds=np.full(n, seed_index, dtype=np.int64), obs=self.states[rows],
            actions=self.actions[rows], rewards=self.rewards[rows], next_obs=self.next_states[rows],
            terminated=self.done[rows], truncated=~ones, learn=ones, chosen=ones,
        )


class OfflineDialogs:
    """Plays dialogs of one seed from start poses away from navigation (no frames spent)."""

    def __init__(
        self,
        rules: EpisodeRules,
        operator: OperatorConfig,
        rewards: DialogRewards,
        vocabulary: tuple[str, ...],
        perception: Perception,
        objs_by_size: bool = False,
    ) -> None:
        """``objs_by_size``: the states hold Objs graded by size rank, as the learner they fill
        the replay of reads them (`gvdn.agents.dqn.reads_size_rank`), whoever plays (the script
        of the warm start, too)."""
        self.rules = rules
        self.world = rules.world
        offsets = rules.viewpoint_offset()
        self.batches = [
            DialogBatch(h, rules.targets, CHUNK, operator, rewards, vocabulary=vocabulary,
                        viewpoint_offset=int(offsets[i]), perception=perception)
            for i, h in enumerate(rules.houses)
        ]  # fmt: skip
        for batch in self.batches:
            batch.objs_by_size = objs_by_size

    def play(
        self,
        agent: Agent,
        seed_index: int,
        targets: NDArray[np.int64],
        poses: NDArray[np.int64],
        hearing: np.random.Generator | None,
        *,
        explore: bool = False,
        progress: float = 0.0,
    ) -> PlayedDialogs:
        """The dialogs of seed ``seed_index``'s agent from global ``poses`` to ``targets``."""
        n = len(poses)
        houses = self.world.house_of_pose(poses)
        offsets = self.world.pose_offset
        success, misled_ = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        turns: list[tuple[NDArray[Any], ...]] = []
        ids_of = {h: np.flatnonzero(houses == h) for h in np.unique(houses).tolist()}
        seeds = np.full(CHUNK, seed_index, dtype=np.int64)
        for start in range(0, max(len(ids) for ids in ids_of.values()), CHUNK):
            parts, chunks = [], []
            for h, ids in ids_of.items():  # a chunk of every house's dialogs, all in lockstep
                chunk = ids[start : start + CHUNK]
                if chunk.size:
                    batch = self.batches[h]
                    batch.hearing.rngs = [] if hearing is None else [hearing]
                    rows = np.arange(len(chunk))
                    batch.start(rows, poses[chunk] - offsets[h], targets[chunk])
                    parts.append((batch, rows, seeds))
                    chunks.append(chunk)
            played = play_lockstep(parts, lambda s, k, c: agent.act(s, k, explore, progress, c))
            turns += [(chunks[t.part][t.rows], t.states, t.actions, t.rewards, t.next_states, t.done)
                      for t in played]  # fmt: skip
            for (batch, rows, _), chunk in zip(parts, chunks, strict=True):
                success[chunk] = batch.success[rows]
                misled_[chunk] = misled(batch.believed[rows], batch.true_room[rows])
        dialog, states, actions, rewards, after, done = (np.concatenate(x) for x in zip(*turns, strict=True))
        order = np.argsort(dialog, kind="stable")  # dialog by dialog, turns in order
        return PlayedDialogs(dialog[order], states[order], actions[order].astype(np.int64),
                             rewards[order], after[order], done[order], success, misled_)  # fmt: skip


@dataclass
class SeedSchedule:
    """One seed's place in the schedule (checkpointed)."""

    warm_started: bool = False
    warm_start: dict[str, Any] = field(default_factory=dict)
    """what the warm start stored: dialogs, turns, successes"""
    dialogs_since_check: int = 0
    best: float = 0.0
    refreshes: list[dict[str, Any]] = field(default_factory=list)
    """every simulation epoch: dialogs trained before it, its success rate, whether it refreshed"""


class DialogSchedule:
    """TC-Bot's warm start and replay refresh for the dialog DQN of a seed group."""

    def __init__(
        self,
        config: DialogDQNConfig,
        agent: Any,
        script: RuleDialogAgent,
        offline: OfflineDialogs,
        offline_seeds: list[int],
        hearing: list[np.random.Generator] | None,
    ) -> None:
        self.config = config
        self.agent = agent
        """the dialog DQN (`DQNGroup`: ``store``, ``clear_buffer``, ``train_steps``, ``buffer``)"""
        self.script = script
        self.offline = offline
        self.rngs = [np.random.default_rng(s) for s in offline_seeds]
        self.hearing = hearing
        self.seeds = [SeedSchedule() for _ in offline_seeds]

    @property
    def active(self) -> bool:
        """Whether there is anything to do."""
        return self.config.warm_starts or self.config.refreshes

    def _starts(self, s: int, n: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        return evaluation_set(self.offline.world, self.rngs[s], n)

    def _hearing(self, s: int) -> np.random.Generator | None:
        return None if self.hearing is None else self.hearing[s]

    # -- warm start --------------------------------------------------------------------------

    def warm_start(self) -> None:
        """Fill every seed's buffer with script dialogs (once; a resumed run has done it)."""
        c = self.config
        for s, state in enumerate(self.seeds):
            if state.warm_started or not c.warm_starts:
                state.warm_started = True
                continue
            targets, poses = self._starts(s, c.warm_start_dialogs)
            played = self.offline.play(self.script, s, targets, poses, self._hearing(s))
            fits = np.cumsum(played.turns) <= self.agent.buffer.capacity
            kept = int(np.argmin(fits)) if not fits.all() else len(fits)
            self.agent.store(played.transitions(s, played.dialog < kept))
            state.warm_start = {"dialogs": kept, "turns": int(played.turns[:kept].sum()),
                                "successes": int(played.success[:kept].sum()),
                                "misled": int(played.misled[:kept].sum()),
                                "navigation_frames": 0}  # fmt: skip
            state.warm_started = True
        if c.warm_starts and c.warm_start_steps > 0:
            self.agent.train_steps(np.full(len(self.seeds), c.warm_start_steps, dtype=np.int64))

    # -- replay refresh ----------------------------------------------------------------------

    def dialogs_ended(self, per_seed: NDArray[np.int64], trained: NDArray[np.int64], progress: float) -> None:
        """Count training dialogs; run a due simulation epoch (and refresh) per seed.
        ``trained`` is each seed's training dialogs so far, for the record."""
        c = self.config
        if not c.refreshes:
            return
        for s, state in enumerate(self.seeds):
            state.dialogs_since_check += int(per_seed[s])
            if state.dialogs_since_check < c.refresh_every_dialogs:
                continue
            state.dialogs_since_check = 0
            rate = self._epoch(s, progress).success.mean()
            refresh = rate >= state.best and rate >= c.refresh_threshold
            if refresh:
                self.agent.clear_buffer(s)
                refill = self._epoch(s, progress)
                self.agent.store(refill.transitions(s))
            state.best = max(state.best, float(rate))
            state.refreshes.append({"dialogs": int(trained[s]), "success_rate": round(float(rate), 4),
                                    "refreshed": bool(refresh)})  # fmt: skip

    def _epoch(self, s: int, progress: float) -> PlayedDialogs:
        targets, poses = self._starts(s, self.config.refresh_dialogs)
        return self.offline.play(self.agent, s, targets, poses, self._hearing(s), progress=progress)

    # -- checkpoints -------------------------------------------------------------------------

    def state_dict(self, s: int) -> dict[str, Any]:
        """One seed's schedule and generator."""
        return {**self.seeds[s].__dict__, "rng": self.rngs[s].bit_generator.state}

    def load_state_dict(self, s: int, state: dict[str, Any]) -> None:
        """Restore one seed's schedule (a checkpoint without one: nothing was scheduled)."""
        if not state:
            return
        state = dict(state)
        self.rngs[s].bit_generator.state = state.pop("rng")
        self.seeds[s] = SeedSchedule(**state)

    def record(self, s: int) -> dict[str, Any]:
        """What one seed's schedule did, for the run's dialogs.json."""
        state = self.seeds[s]
        return {"warm_start": state.warm_start, "refreshes": state.refreshes}
