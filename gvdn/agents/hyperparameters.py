"""The agents' hyper-parameters, apart from their torch code.

A config (`gvdn.experiments.config`) and the command line's parser read these dataclasses
without importing torch; `gvdn.agents.dqn` and `gvdn.agents.a2c` hold the networks and updates
that use them, and re-export their config.
"""

from __future__ import annotations

from dataclasses import dataclass

from gvdn.errors import ConfigError, check_ranges

MAX_HIDDEN = 4096
"""a bound on hidden units (ours: 60–256), checked before the networks are allocated"""
MAX_BUFFER_SIZE = 1_000_000
"""a bound on replay transitions (ours: 8000): the buffer is allocated whole at the start"""
MAX_BATCH_SIZE = 65_536
"""a bound on a minibatch (ours: 16–256)"""
MAX_N_STEPS = 10_000
"""a bound on A2C's rollout length (ours: 5)"""


@dataclass(frozen=True)
class DQNConfig:
    """Hyper-parameters of one DQN (defaults: the paper's central agent)."""

    hidden: int = 100
    """hidden units ("one hidden layer with 100 hidden nodes", A.2)"""
    gamma: float = 0.9
    """discount factor (A.2)"""
    buffer_size: int = 8000
    """replay capacity ("the experience buffer size is 8000", A.2)"""
    lr: float = 5e-4
    """RMSProp learning rate (our choice: the paper gives none for the central DQN; measured:
    docs/agents.md)"""
    rmsprop_alpha: float = 0.95
    """RMSProp smoothing (our choice, as in Mnih et al. 2015)"""
    rmsprop_eps: float = 1e-5
    """RMSProp epsilon (our choice)"""
    batch_size: int = 256
    """minibatch size (our choice for the central agent; the paper states 16 for the dialog DQN)"""
    gradient_steps: int = 0
    """minibatch steps per network update; 0 = ``steps_per_frame`` × the frames collected since
    the previous update (our choice: the paper leaves the number open)"""
    steps_per_frame: float = 0.05
    """with ``gradient_steps = 0``: minibatch steps per collected frame (our choice: one step of
    256 per 20 frames keeps the cost per frame constant while episodes shorten; measured:
    docs/agents.md)"""
    max_gradient_steps: int = 0
    """cap on minibatch steps per update, 0 = none (our choice for the dialog DQN: 20, so that
    long dialog loops early in training do not multiply its cost)"""
    update_every_episodes: int = 20
    """network update period ("updated every 20 navigation episodes", A.2)"""
    target_every_episodes: int = 200
    """target-network period ("every 200 navigation episodes", A.2)"""
    learning_starts: int = 500
    """transitions in the buffer before the first update (our choice)"""
    eps_start: float = 1.0
    """initial ε (our choice)"""
    eps_end: float = 0.05
    """final ε (our choice)"""
    eps_decay_fraction: float = 0.3
    """fraction of the training budget over which ε decays linearly (our choice)"""
    max_grad_norm: float = 0.0
    """gradient-norm clip, 0 = none (our choice: the paper clips nothing, and clipping costs
    as much as the rest of a minibatch step on these tiny networks)"""

    def __post_init__(self) -> None:
        check_ranges(self, hidden=f"[1, {MAX_HIDDEN}]", gamma="[0, 1]", lr="> 0",
                     buffer_size=f"[1, {MAX_BUFFER_SIZE}]", batch_size=f"[1, {MAX_BATCH_SIZE}]",
                     rmsprop_alpha="[0, 1)", rmsprop_eps="> 0",
                     gradient_steps=">= 0", steps_per_frame=">= 0", max_gradient_steps=">= 0",
                     update_every_episodes=">= 1", target_every_episodes=">= 1",
                     learning_starts=">= 0", eps_start="[0, 1]", eps_end="[0, 1]",
                     eps_decay_fraction=">= 0", max_grad_norm=">= 0")  # fmt: skip

    def epsilon(self, progress: float) -> float:
        """ε after a fraction ``progress`` of the budget (linear decay, then constant)."""
        if self.eps_decay_fraction <= 0:
            return self.eps_end
        t = min(1.0, progress / self.eps_decay_fraction)
        return self.eps_start + t * (self.eps_end - self.eps_start)


@dataclass(frozen=True)
class A2CConfig:
    """Hyper-parameters of the A2C central agent."""

    hidden: int = 64
    """hidden units of actor and critic ("a hidden layer of 64 units", A.2)"""
    n_steps: int = 5
    """forward steps per update ("the number of forward steps in A2C is 5", A.2)"""
    lr: float = 1e-3
    """RMSProp learning rate. DEVIATION from the paper's 0.00005 (A.2): with it nav-a2c stays
    at the random policy's success (the measurement: docs/agents.md, "Where we depart from
    the paper"). Set ``a2c.lr = 5e-5`` for the paper's value."""
    critic_lr: float = 0.0
    """RMSProp learning rate of the critic, 0 = the same as ``lr`` (our choice: one rate)"""
    gamma: float = 0.9
    """discount factor (our choice: the paper's γ for its DQNs)"""
    entropy_coef: float = 0.01
    """entropy bonus weight (our choice)"""
    value_coef: float = 0.5
    """value-loss weight (our choice, as in Mnih et al. 2016)"""
    max_grad_norm: float = 0.5
    """gradient-norm clip (our choice, as in OpenAI baselines' A2C)"""
    rmsprop_alpha: float = 0.99
    """RMSProp smoothing (our choice, as in OpenAI baselines' A2C)"""
    rmsprop_eps: float = 1e-5
    """RMSProp epsilon (our choice)"""
    imitate_commands: bool = False
    """whether the actor's loss includes the operator's commands the robot executed (our
    choice: no; the critic learns from them either way). They were not drawn from π, so an
    on-policy gradient on them is biased (measured: docs/agents.md)"""
    gradients: str = "fused"
    """how the loss's gradients are computed: ``autograd`` (`a2c_loss`, read top to bottom) or
    ``fused`` (`gvdn.agents.fused.a2c_gradients`, the same gradients written out in closed
    form, equal up to float rounding: tests/agents/test_a2c.py). The published runs used
    ``fused``; docs/benchmarks.md ("A2C's update") measures what it saves"""

    def __post_init__(self) -> None:
        if self.gradients not in ("fused", "autograd"):
            raise ConfigError(f"a2c.gradients must be 'fused' or 'autograd', got {self.gradients!r}")
        check_ranges(self, hidden=f"[1, {MAX_HIDDEN}]", n_steps=f"[1, {MAX_N_STEPS}]", lr="> 0",
                     critic_lr=">= 0",
                     gamma="[0, 1]", entropy_coef=">= 0", value_coef=">= 0",
                     max_grad_norm=">= 0", rmsprop_alpha="[0, 1)", rmsprop_eps="> 0")  # fmt: skip
