#!/usr/bin/env python3
"""Drive a Gymnasium Flappy Bird environment with pbbot through the agent protocol.

The adapter only translates what the game shows (positions) into protocol observations; it
passes no physics constant. pbbot fits gravity, the flap and the pipes online.

    python pbbot_bridge.py --pbbot ../../target/release/pbbot --games 20 --budget-ms 1.5
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import flappy_bird_gymnasium  # noqa: E402,F401  (registers FlappyBird-v0)
import gymnasium  # noqa: E402

# What the screen shows of flappy-bird-gymnasium 0.4.0: the bird's sprite and where it sits,
# the pipe width, the ground line and the screen size (its constants.py). Geometry only.
BIRD_X, BIRD_W, BIRD_H = 57, 34, 24
PIPE_W = 52
SCREEN_W, SCREEN_H = 288, 512
GROUND_Y = SCREEN_H * 0.79


def observation(features):
    """The 12 unnormalised features → a protocol observation (velocity and rotation unused)."""
    pipes = []
    for i in range(3):
        x, top, bottom = features[3 * i : 3 * i + 3]
        # The env reports a pipe that is not on screen as (screen width, 0, screen height).
        if x >= SCREEN_W and top == 0 and bottom == SCREEN_H:
            continue
        pipes.append({"x": float(x), "gap_top": float(top), "gap_bottom": float(bottom), "width": PIPE_W})
    return {
        "type": "obs",
        "bird": {"x": BIRD_X, "y": float(features[9]), "w": BIRD_W, "h": BIRD_H},
        "pipes": pipes,
        "ground_y": GROUND_Y,
        "screen": {"w": SCREEN_W, "h": SCREEN_H},
    }


class Bot:
    """A `pbbot serve --stdio` child process."""

    def __init__(self, command):
        self.proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        reply = self.ask({"type": "hello", "version": 1})
        if reply.get("actions") != ["idle", "flap"]:
            raise RuntimeError(f"unexpected hello: {reply}")

    def ask(self, message):
        self.proc.stdin.write(json.dumps(message) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("pbbot closed the connection")
        reply = json.loads(line)
        if reply.get("type") == "error":
            raise RuntimeError(reply["message"])
        return reply

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def play(bot, env, seed, max_score):
    features, _ = env.reset(seed=seed)
    bot.ask({"type": "reset", "seed": seed})
    score = frames = 0
    while True:
        action = bot.ask(observation(features))["action"]
        features, _, terminated, truncated, info = env.step(action)
        frames += 1
        score = info.get("score", score)
        if terminated or truncated or (max_score and score >= max_score):
            bot.ask({"type": "end", "score": int(score)})
            return {"seed": seed, "score": int(score), "frames": frames}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pbbot", default="pbbot", help="path of the pbbot binary")
    p.add_argument("--games", type=int, default=20)
    p.add_argument("--seed", type=int, default=0, help="game k uses seed + k")
    p.add_argument("--max-score", type=int, default=0, help="stop a game at this score (0: no cap)")
    p.add_argument("--budget-ms", type=float)
    p.add_argument("--budget-samples", type=int)
    p.add_argument("--agent", default="pb-uniform")
    p.add_argument("--out", help="write the JSON summary here too")
    a = p.parse_args()
    command = [a.pbbot, "serve", "--stdio", "--agent", a.agent]
    if a.budget_samples:
        command += ["--budget-samples", str(a.budget_samples)]
    elif a.budget_ms:
        command += ["--budget-ms", str(a.budget_ms)]
    env = gymnasium.make("FlappyBird-v0", use_lidar=False, normalize_obs=False)
    bot = Bot(command)
    games = []
    for k in range(a.games):
        games.append(play(bot, env, a.seed + k, a.max_score))
        print(f"game {k}: score {games[-1]['score']} in {games[-1]['frames']} frames", file=sys.stderr)
    bot.close()
    scores = [g["score"] for g in games]
    summary = {
        "env": "FlappyBird-v0 (flappy-bird-gymnasium)",
        "agent": a.agent,
        "budget": f"{a.budget_ms}ms" if a.budget_ms and not a.budget_samples else f"N={a.budget_samples}",
        "games": games,
        "mean_score": statistics.mean(scores),
        "median_score": statistics.median(scores),
        "max_score": max(scores),
    }
    text = json.dumps(summary, indent=2)
    if a.out:
        tmp = a.out + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, a.out)
    print(text)


if __name__ == "__main__":
    main()
