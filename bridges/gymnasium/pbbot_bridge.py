#!/usr/bin/env python3
"""Drive a Gymnasium Flappy Bird environment with pbbot, in-process or over the agent protocol.

The adapter only translates what the game shows (positions) into protocol observations; it
passes no physics constant. pbbot fits gravity, the flap and the pipes online.

    python pbbot_bridge.py --in-process --games 20 --budget-ms 1.5      # pip install ./crates/python
    python pbbot_bridge.py --pbbot ../../target/release/pbbot --games 20  # pbbot serve --stdio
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
    """The 12 unnormalised features → a protocol observation dict (velocity and rotation unused)."""
    pipes = []
    for i in range(3):
        x, top, bottom = features[3 * i : 3 * i + 3]
        # The env reports a pipe that is not on screen as (screen width, 0, screen height).
        if x >= SCREEN_W and top == 0 and bottom == SCREEN_H:
            continue
        pipes.append({"x": float(x), "gap_top": float(top), "gap_bottom": float(bottom), "width": PIPE_W})
    return {
        "bird": {"x": BIRD_X, "y": float(features[9]), "w": BIRD_W, "h": BIRD_H},
        "pipes": pipes,
        "ground_y": GROUND_Y,
        "screen": {"w": SCREEN_W, "h": SCREEN_H},
    }


class ProtocolBot:
    """A `pbbot serve --stdio` child process (the JSON-lines protocol any language can speak)."""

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

    def reset(self, seed):
        self.ask({"type": "reset", "seed": seed})

    def act(self, obs):
        return self.ask({"type": "obs", **obs})["action"]

    def end(self, score):
        self.ask({"type": "end", "score": score})

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


class InProcessBot:
    """`pbbot.Bot` in this process (the Python package: `pip install ./crates/python`)."""

    def __init__(self, **kwargs):
        import pbbot

        self.bot = pbbot.Bot(**kwargs)

    def reset(self, seed):
        self.bot.reset(seed)

    def act(self, obs):
        return self.bot.act(obs)

    def end(self, score):
        self.bot.game_over()

    def close(self):
        pass


def play(bot, env, seed, max_score):
    features, _ = env.reset(seed=seed)
    bot.reset(seed)
    score = frames = 0
    while True:
        action = bot.act(observation(features))
        features, _, terminated, truncated, info = env.step(action)
        frames += 1
        score = info.get("score", score)
        if terminated or truncated or (max_score and score >= max_score):
            bot.end(int(score))
            return {"seed": seed, "score": int(score), "frames": frames}


def run(bot, games, seed=0, max_score=0, agent="pb-uniform", budget=""):
    """Plays `games` games of FlappyBird-v0 (game k seeded `seed + k`); the summary dict."""
    env = gymnasium.make("FlappyBird-v0", use_lidar=False, normalize_obs=False)
    played = []
    for k in range(games):
        played.append(play(bot, env, seed + k, max_score))
        print(f"game {k}: score {played[-1]['score']} in {played[-1]['frames']} frames", file=sys.stderr)
    bot.close()
    scores = [g["score"] for g in played]
    return {
        "env": "FlappyBird-v0 (flappy-bird-gymnasium)",
        "agent": agent,
        "budget": budget,
        "games": played,
        "mean_score": statistics.mean(scores),
        "median_score": statistics.median(scores),
        "max_score": max(scores),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pbbot", default="pbbot", help="path of the pbbot binary (protocol mode)")
    p.add_argument("--in-process", action="store_true", help="use the pbbot Python package instead of a child process")
    p.add_argument("--games", type=int, default=20)
    p.add_argument("--seed", type=int, default=0, help="game k uses seed + k")
    p.add_argument("--max-score", type=int, default=0, help="stop a game at this score (0: no cap)")
    p.add_argument("--budget-ms", type=float)
    p.add_argument("--budget-samples", type=int)
    p.add_argument("--agent", default="pb-uniform")
    p.add_argument("--out", help="write the JSON summary here too")
    a = p.parse_args()
    budget = f"{a.budget_ms}ms" if a.budget_ms and not a.budget_samples else f"N={a.budget_samples}"
    if a.in_process:
        kwargs = {"agent": a.agent}
        if a.budget_samples:
            kwargs["budget_samples"] = a.budget_samples
        elif a.budget_ms:
            kwargs["budget_ms"] = a.budget_ms
        bot = InProcessBot(**kwargs)
    else:
        command = [a.pbbot, "serve", "--stdio", "--agent", a.agent]
        if a.budget_samples:
            command += ["--budget-samples", str(a.budget_samples)]
        elif a.budget_ms:
            command += ["--budget-ms", str(a.budget_ms)]
        bot = ProtocolBot(command)
    summary = run(bot, a.games, a.seed, a.max_score, a.agent, budget)
    text = json.dumps(summary, indent=2)
    if a.out:
        tmp = a.out + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, a.out)
    print(text)


if __name__ == "__main__":
    main()
