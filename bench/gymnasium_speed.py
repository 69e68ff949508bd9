#!/usr/bin/env python3
"""Steps per second of the PyPI package flappy-bird-gymnasium (one core, no rendering), to
compare with `pbbot bench`'s env_steps_per_s. Not part of CI.

    python3 -m venv /tmp/fbg && /tmp/fbg/bin/pip install flappy-bird-gymnasium
    SDL_VIDEODRIVER=dummy /tmp/fbg/bin/python bench/gymnasium_speed.py
"""
import statistics
import time

import flappy_bird_gymnasium  # noqa: F401  (registers FlappyBird-v0)
import gymnasium

env = gymnasium.make("FlappyBird-v0", use_lidar=False)
rates = []
for repeat in range(5):
    env.reset(seed=repeat)
    steps, start = 0, time.perf_counter()
    while steps < 20_000:
        # flap every 12 frames: survives for a while without a policy
        _, _, terminated, truncated, _ = env.step(1 if steps % 12 == 0 else 0)
        steps += 1
        if terminated or truncated:
            env.reset()
    rates.append(steps / (time.perf_counter() - start))
print(f"flappy-bird-gymnasium steps/s (median of 5): {statistics.median(rates):.0f}")
