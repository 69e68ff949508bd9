#!/usr/bin/env python3
"""How many plans a plain-Python Algorithm 1 draws per millisecond on this machine.

The paper's bot was Python; its budgets are wall-clock (ε = 1.5, 30, 40 ms). This is the same
rollout as pbbot's (θ ~ Dirichlet(α); each frame flaps with probability θ_flap; the bird moves
by the fitted DQN physics; the plan dies on the first overlap with a pipe or the ground) in
pure Python, no numpy, so that an ε of the paper can be placed on pbbot's sample axis N:
"the paper's 1.5 ms ≈ N plans in Python".

    python3 bench/python_rollout.py --out results/python-rollout.json
"""

import argparse
import random
import statistics
import sys
import time

from results_file import report

# The DQN replica's physics, as pbbot fits it: gravity 1, a flap sets the velocity to -9,
# terminal speed 10, pipes 52 wide moving 4 px a frame with 100 px gaps.
GRAVITY, FLAP, MAX_FALL = 1.0, -9.0, 10.0
BIRD_X, BIRD_W, BIRD_H = 57.0, 34.0, 24.0
PIPE_W, PIPE_SPEED, GAP = 52.0, 4.0, 100.0
GROUND = 404.48


def rollout(y, v, pipes, theta_flap, horizon, rng):
    """(frames survived by one sampled plan, horizon if it survives; its flaps)."""
    xs = [p[0] for p in pipes]
    flaps = 0
    for t in range(horizon):
        if rng.random() < theta_flap:
            v = FLAP
            flaps += 1
        else:
            v = min(v + GRAVITY, MAX_FALL)
        y += v
        if y + BIRD_H >= GROUND - 1:
            return t, flaps
        for i, (_, gap_top) in enumerate(pipes):
            xs[i] -= PIPE_SPEED
            x = xs[i]
            if x < BIRD_X + BIRD_W and x + PIPE_W > BIRD_X and (y < gap_top or y + BIRD_H > gap_top + GAP):
                return t, flaps
    return horizon, flaps


def decide(budget_ms, rng, horizon=60):
    """Algorithm 1 for `budget_ms` from a mid-game state; returns the plans drawn."""
    y, v = 250.0, -3.0
    pipes = [(180.0, 170.0), (324.0, 220.0)]
    alpha = [1.0, 1.0]  # (flap, idle)
    deadline = time.perf_counter() + budget_ms / 1000.0
    plans = 0
    while time.perf_counter() < deadline:
        g_flap = rng.gammavariate(alpha[0], 1.0)
        g_idle = rng.gammavariate(alpha[1], 1.0)
        theta = g_flap / (g_flap + g_idle)
        plans += 1
        survived, flaps = rollout(y, v, pipes, theta, horizon, rng)
        if survived == horizon:
            # The survivors' action counts join α, as in the paper.
            alpha[0] += flaps
            alpha[1] += horizon - flaps
    return plans


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--decisions", type=int, default=300, help="decisions per budget")
    p.add_argument("--out", help="write the JSON here too (atomically)")
    a = p.parse_args()
    rng = random.Random(0)
    result = {"python": ".".join(map(str, sys.version_info[:3]))}
    for eps in (1.5, 30.0, 40.0):
        n = a.decisions if eps < 10 else max(20, a.decisions // 10)
        counts = [decide(eps, rng) for _ in range(n)]
        result[f"plans_eps{eps:g}_median"] = statistics.median(counts)
        result[f"plans_per_ms_eps{eps:g}"] = statistics.median(counts) / eps
    report(result, a.out)


if __name__ == "__main__":
    main()
