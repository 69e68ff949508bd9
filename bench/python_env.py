#!/usr/bin/env python3
"""Speed of the Python package against the Flappy Bird people use from Python today.

In one run on this machine: steps/s of ``pbbot.FlappyBirdEnv`` (features) from a Python loop,
env-steps/s of ``pbbot.FlappyBirdVectorEnv`` with 1, 64 and 1024 envs, of flappy-bird-gymnasium
0.4.0 alone and in Gymnasium's ``SyncVectorEnv``, the ratios, and ``Bot.act``'s overhead over
the Rust decision it wraps. Medians of ``--repeats`` runs each.

    python bench/python_env.py --out results/python-bench.json   # needs pip install ./crates/python[test]
"""

import argparse
import os
import statistics
import time

from results_file import report

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


def median_rate(repeats, run):
    """Median of ``run()``'s (units, seconds) as units per second."""
    rates = []
    for _ in range(repeats):
        units, seconds = run()
        rates.append(units / seconds)
    return statistics.median(rates)


def single_env(env_factory, steps, actions):
    def run():
        env = env_factory()
        env.reset(seed=0)
        step, reset = env.step, env.reset
        t = time.perf_counter()
        for i in range(steps):
            _, _, terminated, truncated, _ = step(actions[i & 1023])
            if terminated or truncated:
                reset()
        return steps, time.perf_counter() - t

    return run


def vector_env(env_factory, num_envs, steps, actions):
    def run():
        env = env_factory(num_envs)
        env.reset(seed=0)
        step = env.step
        t = time.perf_counter()
        for i in range(steps):
            step(actions[i & 15])
        elapsed = time.perf_counter() - t
        env.close()
        return steps * num_envs, elapsed

    return run


def act_overhead_us(decisions):
    """Medians, in µs, of (wall time of ``Bot.act`` from Python) − (the Rust agent's ``act``: the
    boundary's cost) and of (the Rust agent's ``act``) − (its decision, Algorithm 1 alone: the
    fit and the world set-up, the same in ``pbbot eval``)."""
    import pbbot

    env = pbbot.FlappyBirdEnv(obs="positions")
    bot = pbbot.Bot(budget_samples=32)
    obs, info = env.reset(seed=0)
    bot.reset(info["seed"])
    boundary, outside_decision = [], []
    for _ in range(decisions):
        t = time.perf_counter_ns()
        action = bot.act(obs)
        wall = time.perf_counter_ns() - t
        d = bot.last_decision
        boundary.append(wall / 1e3 - d["act_ms"] * 1e3)
        outside_decision.append((d["act_ms"] - d["decision_ms"]) * 1e3)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            obs, info = env.reset()
            bot.reset(info["seed"])
    return statistics.median(boundary), statistics.median(outside_decision)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--scale", type=float, default=1.0, help="multiplies every step count")
    p.add_argument("--out", help="write the JSON here too (atomically)")
    a = p.parse_args()

    import flappy_bird_gymnasium  # noqa: F401  (registers FlappyBird-v0)
    import gymnasium
    import numpy as np
    import pbbot

    rng = np.random.default_rng(0)
    flaps = (rng.random(1024) < 0.1).astype(np.int64).tolist()
    s = lambda n: max(1, int(n * a.scale))  # noqa: E731
    r = {}
    r["pbbot_env_steps_per_s"] = median_rate(
        a.repeats, single_env(lambda: pbbot.FlappyBirdEnv(obs="features"), s(1_000_000), flaps)
    )
    for n in (1, 64, 1024):
        actions = [(rng.random(n) < 0.1).astype(np.int64) for _ in range(16)]
        r[f"pbbot_vector_{n}_env_steps_per_s"] = median_rate(
            a.repeats,
            vector_env(lambda k: pbbot.FlappyBirdVectorEnv(k, obs="features"), n, s(max(2_000, 4_000_000 // n)), actions),
        )

    def fbg():
        return gymnasium.make("FlappyBird-v0", use_lidar=False)

    r["fbg_env_steps_per_s"] = median_rate(a.repeats, single_env(fbg, s(20_000), flaps))
    sync_envs = 64
    actions = [(rng.random(sync_envs) < 0.1).astype(np.int64) for _ in range(16)]
    r[f"fbg_sync_vector_{sync_envs}_env_steps_per_s"] = median_rate(
        a.repeats,
        vector_env(lambda k: gymnasium.vector.SyncVectorEnv([fbg] * k), sync_envs, s(300), actions),
    )
    r["bot_act_overhead_us"], r["bot_agent_outside_decision_us"] = act_overhead_us(s(3_000))
    r["ratio_env_vs_fbg"] = r["pbbot_env_steps_per_s"] / r["fbg_env_steps_per_s"]
    r["ratio_vector_1024_vs_fbg_sync"] = (
        r["pbbot_vector_1024_env_steps_per_s"] / r[f"fbg_sync_vector_{sync_envs}_env_steps_per_s"]
    )
    r["cores"] = os.cpu_count()
    r["repeats"] = a.repeats
    report(r, a.out)


if __name__ == "__main__":
    main()
