"""PPO on gvdn/Navigation-v0's vector env, in one file (CleanRL's ppo.py, cut to what is used).

    python examples/ppo_vector.py                       # house-I, no dialog, 64 robots
    python examples/ppo_vector.py --total-timesteps 2048 --eval-episodes 20   # a smoke run

The environment is the batched simulator behind Gymnasium's vector API:
``gym.make_vec("gvdn/Navigation-v0", num_envs=N, vectorization_mode="vector_entry_point")``.
Its autoreset mode is SAME_STEP: a robot whose episode ended is already in its next episode in
the observation ``step`` returns (the last one is ``info["final_obs"]``), so the rollout needs
no extra step per episode. The 50-step truncation is the task's failure (−5), an end like
success, so neither end is bootstrapped. Every
``--eval-every`` updates the greedy policy (argmax) plays ``--eval-episodes`` fresh episodes,
noise on; the run stops when greedy success reaches ``--target-success``.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

import gvdn  # noqa: F401  (registers gvdn/Navigation-v0)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--house", default="house-I")
    p.add_argument("--data-dir", default=None, help="house data (default: $GVDN_DATA_DIR or the cache)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--total-timesteps", type=int, default=1_000_000)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--num-steps", type=int, default=64, help="steps per robot per rollout")
    p.add_argument("--learning-rate", type=float, default=1e-3)
    p.add_argument("--gamma", type=float, default=0.97)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--num-minibatches", type=int, default=4)
    p.add_argument("--update-epochs", type=int, default=4)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.01)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--reward-scale", type=float, default=0.1, help="rewards are multiplied by it")
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--eval-every", type=int, default=20, help="updates between greedy evaluations")
    p.add_argument("--eval-episodes", type=int, default=500)
    p.add_argument("--target-success", type=float, default=0.9)
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    return p.parse_args(argv)


def layer(n_in: int, n_out: int, std: float = np.sqrt(2)) -> nn.Linear:
    lin = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim: int, n_actions: int, hidden: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(layer(obs_dim, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(),
                                    layer(hidden, 1, 1.0))  # fmt: skip
        self.actor = nn.Sequential(layer(obs_dim, hidden), nn.Tanh(), layer(hidden, hidden), nn.Tanh(),
                                   layer(hidden, n_actions, 0.01))  # fmt: skip

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def act(self, x: torch.Tensor, action: torch.Tensor | None = None) -> tuple[torch.Tensor, ...]:
        dist = Categorical(logits=self.actor(x))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.value(x)


def make_envs(args: argparse.Namespace, num_envs: int) -> gym.vector.VectorEnv:
    kwargs = {} if args.data_dir is None else {"data_dir": args.data_dir}
    return gym.make_vec("gvdn/Navigation-v0", num_envs=num_envs, vectorization_mode="vector_entry_point",
                        house=args.house, **kwargs)  # fmt: skip


@torch.no_grad()
def greedy_success(agent: Agent, envs: gym.vector.VectorEnv, episodes: int, seed: int) -> float:
    """Success of the argmax policy on each robot's first episode (``envs`` has ``episodes``
    robots), noise on."""
    obs, _ = envs.reset(seed=seed)
    finished = np.zeros(envs.num_envs, dtype=bool)
    success = np.zeros(envs.num_envs, dtype=bool)
    while not finished.all():
        actions = agent.actor(torch.as_tensor(obs)).argmax(-1).numpy()
        obs, _, terminated, truncated, _ = envs.step(actions)
        success |= terminated & ~finished
        finished |= terminated | truncated
    return float(success[:episodes].mean())


def main(argv: list[str] | None = None) -> dict[str, float]:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    envs = make_envs(args, args.num_envs)
    eval_envs = make_envs(args, args.eval_episodes)
    obs_dim = envs.single_observation_space.shape[0]
    n_actions = int(envs.single_action_space.n)
    agent = Agent(obs_dim, n_actions, args.hidden)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    n, t_max = args.num_envs, args.num_steps
    batch_size = n * t_max
    minibatch = batch_size // args.num_minibatches
    updates = max(1, args.total_timesteps // batch_size)
    obs_buf = torch.zeros((t_max, n, obs_dim))
    act_buf = torch.zeros((t_max, n), dtype=torch.long)
    logp_buf = torch.zeros((t_max, n))
    rew_buf = torch.zeros((t_max, n))
    done_buf = torch.zeros((t_max, n))
    val_buf = torch.zeros((t_max, n))

    start = time.perf_counter()
    next_obs = torch.as_tensor(envs.reset(seed=args.seed)[0])
    frames, success, episodes, wins = 0, 0.0, 0, 0
    for update in range(1, updates + 1):
        for t in range(t_max):
            obs_buf[t] = next_obs
            with torch.no_grad():
                action, logp, _, value = agent.act(next_obs)
            obs, reward, terminated, truncated, info = envs.step(action.numpy())
            reward = torch.as_tensor(reward, dtype=torch.float32) * args.reward_scale
            act_buf[t], logp_buf[t], val_buf[t], rew_buf[t] = action, logp, value, reward
            done_buf[t] = torch.as_tensor(terminated | truncated, dtype=torch.float32)
            next_obs = torch.as_tensor(obs)
            episodes += int((terminated | truncated).sum())
            wins += int(terminated.sum())
        frames += batch_size

        with torch.no_grad():  # generalized advantage estimation
            next_value = agent.value(next_obs)
            advantages = torch.zeros_like(rew_buf)
            gae = torch.zeros(n)
            for t in reversed(range(t_max)):
                value_after = next_value if t == t_max - 1 else val_buf[t + 1]
                live = 1.0 - done_buf[t]
                delta = rew_buf[t] + args.gamma * value_after * live - val_buf[t]
                gae = delta + args.gamma * args.gae_lambda * live * gae
                advantages[t] = gae
            returns = advantages + val_buf

        b_obs, b_act = obs_buf.reshape(-1, obs_dim), act_buf.reshape(-1)
        b_logp, b_adv = logp_buf.reshape(-1), advantages.reshape(-1)
        b_ret, b_val = returns.reshape(-1), val_buf.reshape(-1)
        for _ in range(args.update_epochs):
            order = torch.randperm(batch_size)
            for lo in range(0, batch_size, minibatch):
                mb = order[lo : lo + minibatch]
                _, logp, entropy, value = agent.act(b_obs[mb], b_act[mb])
                ratio = (logp - b_logp[mb]).exp()
                adv = b_adv[mb]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg_loss = torch.max(-adv * ratio, -adv * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_clipped = b_val[mb] + (value - b_val[mb]).clamp(-args.clip_coef, args.clip_coef)
                v_loss = 0.5 * torch.max((value - b_ret[mb]) ** 2, (v_clipped - b_ret[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        if update % args.eval_every == 0 or update == updates:
            success = greedy_success(agent, eval_envs, args.eval_episodes, seed=10_000 + update)
            train_rate = wins / max(episodes, 1)
            print(json.dumps({"frames": frames, "seconds": round(time.perf_counter() - start, 1),
                              "train_success": round(train_rate, 3), "greedy_success": success}),
                  flush=True)  # fmt: skip
            episodes = wins = 0
            if success >= args.target_success:
                break
    result = {"frames": frames, "seconds": round(time.perf_counter() - start, 1), "greedy_success": success}
    print(json.dumps({"done": result}), flush=True)
    return result


if __name__ == "__main__":
    from gvdn.errors import GvdnError

    try:
        main()
    except GvdnError as exc:  # no house data, say: one line and exit status 2, not a traceback
        import sys

        print(f"ppo_vector.py: error: {' '.join(str(exc).split())}", file=sys.stderr)
        raise SystemExit(2) from None
