"""PPO throughput with the batched embedding reward against plain PPO on the same control env.

    python -m bench.embedding_reward_speed [--envs pendulum reacher halfcheetah] [--timesteps 40960] [--rounds 2]

Side by side means interleaved on one core while the other core works too. Each of the two cores
runs one process holding two PPO models of the env, plain PPO and a variant with the embedding
reward, and trains them in turns, one rollout and update (``n_envs × n_steps`` steps) at a time,
the order flipped each turn. Each pair of neighbouring turns gives one ratio, so this VM's drift
over minutes (±10-20 %, the cores drifting apart too) falls on both models of a pair: a previous
design, the two models in two processes at once, one per core, scattered from 0.75 to 1.10 on the
same code. Core 0 runs plain against ``embedding`` and core 1 plain against ``cost only``, both
at once (both cores busy, the way ``train_ppo`` runs with 2 workers); the next round swaps the
cores. Each model keeps its own global RNG states (torch, numpy, random) across turns, so a model
learns as it would alone. Same PPO params (one torch thread), seed and budget. Two variants:

- ``embedding``: the embedding scheme as it trains. It also learns differently from plain PPO, and
  what a policy does changes what the simulator costs (contacts, where episodes go);
- ``cost only``: the embedding reward computed at every step, PPO handed the sparse one: plain
  PPO's learning bit for bit (the bench checks that the two end with equal weights), plus the
  wrapper's cost alone. This is what the scheme costs.

The table shows each variant's fps over plain's (all turns but the first), with a 95 % bootstrap
interval over the turn pairs, and one minus the share of the embedding model's training time spent
in the wrapper's step (reward included), timed inside those turns. The call-time column times one
batched reward call the way it was computed before the numpy encoder (torch, every goal state on
every call) and as it is now. The encoder is the trained ``models/<env>/cpc.pt`` when present,
otherwise an untrained CPC of the env's config: the cost is the same. Target: >= 0.95.
"""

from __future__ import annotations

import argparse
import hashlib
import multiprocessing
import os
import random
import time
from pathlib import Path

import numpy as np
import torch
from scipy.stats import bootstrap

from pcrl.envs import make_env
from pcrl.params import load_params
from pcrl.representation.cpc import CPC, load_cpc
from pcrl.representation.frozen import torch_embedding
from pcrl.rl.ppo import build_ppo
from pcrl.rl.rewards.embedding import embedding_distance_reward
from pcrl.rl.rewards.shaped import ShapedReward

ROOT = Path(__file__).resolve().parents[1]


class TimedShapedReward(ShapedReward):
    """Adds up the seconds spent in this wrapper's own part of each step (the batched reward)."""

    seconds = 0.0

    def shape(self, *step):
        t0 = time.perf_counter()
        out = super().shape(*step)
        TimedShapedReward.seconds += time.perf_counter() - t0
        return out


class CostOnly(ShapedReward):
    """Computes the shaped rewards (all the cost) but returns the sparse ones (plain PPO's learning)."""

    def step_wait(self):
        obs, _, dones, infos = super().step_wait()
        return obs, np.array([info["sparse_reward"] for info in infos], dtype=np.float32), dones, infos


def env_parts(env: str):
    """The env's config, its factory, the encoder (trained when committed) and its embedding reward."""
    cfg = load_params(ROOT / "params.yaml").envs[env]
    make = lambda: make_env(cfg)  # noqa: E731
    checkpoint = ROOT / "models" / env / "cpc.pt"
    cpc = load_cpc(checkpoint) if checkpoint.exists() else CPC(make().observation_space.shape, cfg.cpc)
    return cfg, make, cpc, embedding_distance_reward(make(), cpc)


WRAPPERS = {"plain": None, "embedding": TimedShapedReward, "cost only": CostOnly}
"""Each variant's wrapper of the env's VecEnv, given its embedding reward."""


def variant_model(env: str, wrapper: type[ShapedReward] | None):
    """A PPO model of ``env`` ready to learn, its VecEnv wrapped in ``wrapper`` with the embedding reward."""
    cfg, make, _, reward = env_parts(env)
    return build_ppo(make, cfg.ppo, seed=0, wrap=wrapper and (lambda v: wrapper(v, reward)))


class OwnRng:
    """The global RNG states (torch, numpy, random) of one model, swapped in for its turns."""

    def __init__(self) -> None:
        self.states = torch.get_rng_state(), np.random.get_state(), random.getstate()

    def __enter__(self) -> None:
        torch.set_rng_state(self.states[0]), np.random.set_state(self.states[1]), random.setstate(self.states[2])

    def __exit__(self, *exc) -> None:
        self.states = torch.get_rng_state(), np.random.get_state(), random.getstate()


def weights_digest(model) -> str:
    return hashlib.sha256(b"".join(t.numpy().tobytes() for t in model.policy.state_dict().values())).hexdigest()


def turns_job(env: str, variant: str, timesteps: int, core: int, start, results) -> None:
    """In its own process on ``core``: builds plain PPO and ``variant``, waits for the other core's
    job, then trains the two in turns of one rollout, the order flipped each turn. Puts the seconds
    of every turn of each model, the wrapper's seconds per turn, and the weights' digests."""
    os.sched_setaffinity(0, {core})
    torch.set_num_threads(1)
    models, rngs = {}, {}
    for name in ("plain", variant):  # each model built from the same seeded global state, as alone
        models[name] = variant_model(env, WRAPPERS[name])
        rngs[name] = OwnRng()
    chunk = models["plain"].n_steps * models["plain"].n_envs
    seconds = {name: [] for name in models}
    wrapper_seconds = []
    start.wait()
    for turn in range(timesteps // chunk):
        for name in list(models)[:: 1 if turn % 2 == 0 else -1]:
            TimedShapedReward.seconds = 0.0
            with rngs[name]:
                t0 = time.perf_counter()
                models[name].learn(chunk, reset_num_timesteps=False)
                seconds[name].append(time.perf_counter() - t0)
            if name == "embedding":
                wrapper_seconds.append(TimedShapedReward.seconds)
    digests = {name: weights_digest(model) for name, model in models.items()}
    results.put((variant, seconds, wrapper_seconds, digests))


def round_at_once(env: str, variants: tuple[str, str], timesteps: int) -> dict:
    """Both cores' jobs at the same time, ``variants[i]`` (against plain) on core ``i``."""
    ctx = multiprocessing.get_context("spawn")
    start, results = ctx.Barrier(2), ctx.Queue()
    jobs = [
        ctx.Process(target=turns_job, args=(env, variant, timesteps, core, start, results))
        for core, variant in enumerate(variants)
    ]
    for job in jobs:
        job.start()
    out = {variant: rest for variant, *rest in (results.get() for _ in jobs)}
    for job in jobs:
        job.join()
        if job.exitcode != 0:
            raise SystemExit(f"embedding_reward_speed: a {env} job failed (exit {job.exitcode})")
    return out


def ratio_interval(plain: list[float], other: list[float]) -> str:
    """fps of ``other`` over ``plain`` (total seconds), and a 95 % bootstrap interval over turn pairs."""
    ratio = lambda p, o, axis=-1: np.sum(p, axis=axis) / np.sum(o, axis=axis)  # noqa: E731
    ci = bootstrap((np.array(plain), np.array(other)), ratio, paired=True, vectorized=True,
                   n_resamples=9999, random_state=0).confidence_interval  # fmt: skip
    return f"{ratio(plain, other):.3f} [{ci.low:.3f}, {ci.high:.3f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["pendulum", "reacher", "halfcheetah"])
    p.add_argument("--timesteps", type=int, default=40_960, help="per model and round")
    p.add_argument("--rounds", type=int, default=2, help="rounds per env, the cores swapped each")
    args = p.parse_args()
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("embedding_reward_speed: needs 2 cores to keep both busy")
    torch.set_num_threads(1)
    print(f"{args.rounds} rounds per env, {args.timesteps} steps per model and round, in turns of one rollout\n")
    print("| env | encoder | plain PPO fps | embedding / plain | cost only / plain | cost only learned as plain | "
          "reward call µs: torch / numpy | 1 − in-run wrapper share |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for env in args.envs:
        plain, other = {"embedding": [], "cost only": []}, {"embedding": [], "cost only": []}  # paired by turn
        wrapper, same = [], True
        for r in range(args.rounds):
            variants = ("embedding", "cost only") if r % 2 == 0 else ("cost only", "embedding")
            for variant, (turns, wrapper_turns, digests) in round_at_once(env, variants, args.timesteps).items():
                plain[variant] += turns["plain"][1:]
                other[variant] += turns[variant][1:]
                wrapper += wrapper_turns[1:]
                same &= variant != "cost only" or digests["plain"] == digests["cost only"]
        cfg, make, cpc, reward = env_parts(env)
        chunk = cfg.ppo.n_steps * cfg.ppo.n_envs
        encoder = "trained" if (ROOT / "models" / env / "cpc.pt").exists() else "untrained"
        all_plain = plain["embedding"] + plain["cost only"]
        print(
            f"| {env} | {encoder} | {chunk * len(all_plain) / sum(all_plain):,.0f} | "
            f"{ratio_interval(plain['embedding'], other['embedding'])} | "
            f"{ratio_interval(plain['cost only'], other['cost only'])} | {'yes' if same else 'NO'} | "
            f"{reward_call_us(torch_reward(make(), cpc), make(), cfg.ppo.n_envs):.0f} / "
            f"{reward_call_us(reward, make(), cfg.ppo.n_envs):.0f} | "
            f"{1 - sum(wrapper) / sum(other['embedding']):.3f} |",
            flush=True,
        )


def torch_reward(task, cpc: CPC):
    """The embedding reward as it was computed before :mod:`pcrl.representation.frozen`: states and every goal
    state of the batch through the torch encoder on each call (for the call-time column)."""
    embed = torch_embedding(cpc)

    def reward(obs, action, next_obs):
        goals = task.goal_states(next_obs)
        n, g = goals.shape[:2]
        z = embed(np.concatenate([next_obs, goals.reshape(n * g, -1)]))
        z_goal = z[n:].reshape(n, g, -1)
        return -np.square(z[:n, None] - z_goal).sum(axis=-1).min(axis=1) + task.action_penalty(action)

    return reward


def reward_call_us(reward, env, n_envs: int, calls: int = 2000) -> float:
    """Microseconds per batched embedding-reward call for ``n_envs`` transitions."""
    rng = np.random.default_rng(0)
    obs = np.stack([env.observation_space.sample() for _ in range(n_envs)]).clip(-5, 5).astype(np.float32)
    actions = rng.uniform(-1, 1, (n_envs, env.action_space.shape[0])).astype(np.float32)
    reward(obs, actions, obs)
    t0 = time.perf_counter()
    for _ in range(calls):
        reward(obs, actions, obs)
    return (time.perf_counter() - t0) / calls * 1e6


if __name__ == "__main__":
    main()
