#!/usr/bin/env python3
"""Drive Flappy Bird implementations from PyPI with pbbot, in-process or over the agent protocol.

Each adapter only translates what its game shows (positions) into protocol observations; it
passes no physics constant. pbbot fits gravity, the flap and the pipes online.

    python pbbot_bridge.py --in-process --games 20 --budget-ms 1.5      # pip install ./crates/python
    python pbbot_bridge.py --pbbot ../../target/release/pbbot --games 20  # pbbot serve --stdio
    python pbbot_bridge.py --game flappy-bird-env --pbbot ../../target/release/pbbot

Games: flappy-bird-gymnasium 0.4.0 (the default), flappy-bird-env 0.1.6, flappy-bird-gym 0.3.0
(`pip install -r requirements.txt`, then `pip install --no-deps flappy-bird-gym==0.3.0`).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

# Each adapter below only converts what its game shows (the bird's box, the pipes' gaps, the
# ground line, the screen) into protocol observations, from the game's own state after each
# step; the sizes are its sprites' and the death line is its own collision test. None passes a
# physics constant: pbbot fits each game's gravity, flap and pipes online.


class GymnasiumFlappyBird:
    """flappy-bird-gymnasium 0.4.0 (`FlappyBird-v0`, features observation): FlapPyBird's rules
    with three recycled pipes, start velocity −9, no ceiling clamp and a top that only costs
    reward."""

    name = "flappy-bird-gymnasium"
    # Its constants.py: bird sprite and column, pipe width, screen; the ground at 79% of it.
    BIRD_X, BIRD_W, BIRD_H = 57, 34, 24
    PIPE_W = 52
    SCREEN_W, SCREEN_H = 288, 512
    GROUND_Y = SCREEN_H * 0.79
    hints = {}

    def __init__(self):
        import flappy_bird_gymnasium  # noqa: F401  (registers FlappyBird-v0)
        import gymnasium

        self.env = gymnasium.make("FlappyBird-v0", use_lidar=False, normalize_obs=False)
        self.score = 0

    def observation(self, features):
        """The 12 unnormalised features → an observation (velocity and rotation unused)."""
        pipes = []
        for i in range(3):
            x, top, bottom = features[3 * i : 3 * i + 3]
            # The env reports a pipe that is not on screen as (screen width, 0, screen height).
            if x >= self.SCREEN_W and top == 0 and bottom == self.SCREEN_H:
                continue
            pipes.append({"x": float(x), "gap_top": float(top), "gap_bottom": float(bottom), "width": self.PIPE_W})
        self.y = float(features[9])
        return {
            "bird": {"x": self.BIRD_X, "y": self.y, "w": self.BIRD_W, "h": self.BIRD_H},
            "pipes": pipes,
            "ground_y": self.GROUND_Y,
            "screen": {"w": self.SCREEN_W, "h": self.SCREEN_H},
        }

    def reset(self, seed):
        features, _ = self.env.reset(seed=seed)
        self.score = 0
        return self.observation(features)

    def step(self, action):
        """(observation, score, over, cause of death or None)."""
        features, _, terminated, truncated, info = self.env.step(action)
        self.score = int(info.get("score", self.score))
        obs = self.observation(features)
        cause = None
        if terminated:
            cause = "ground" if self.y + self.BIRD_H >= self.GROUND_Y - 1 else "pipe"
        return obs, self.score, terminated or truncated, cause


class FlappyBirdEnv:
    """flappy-bird-env 0.1.6 (Gymnasium, pixel observations): a 60 fps game whose flap is a
    fixed rise over six frames (displacement = v·t + 1.5 t² from the flap, v = −10.5), a top
    of the screen that kills, pipes 5 px a frame and a new pipe only when one is passed (one
    or two on screen), and a death line below the drawn ground. Positions come from its
    `info`; its 800×576 frame is not drawn (the bot does not use pixels)."""

    name = "flappy-bird-env"
    BIRD_W, BIRD_H = 68, 48  # the bird sprite, scaled ×2; the game tests its pixel mask
    PIPE_W = 104
    SCREEN_W, SCREEN_H = 576, 800
    DEATH_Y = 730  # its `terminated`: bird.y + sprite height >= 730; the ground is drawn at 700
    hints = {"death_y": DEATH_Y}

    def __init__(self):
        from flappy_bird_env import FlappyBirdEnv as Game

        class Headless(Game):
            # The pixel observation needs a drawn surface; the adapter reads `info` instead.
            observation = property(lambda self: None)

        self.env = Headless(render_mode=None)

    def observation(self, info):
        self.y = float(info["bird"]["y"])
        return {
            "bird": {"x": float(info["bird"]["x"]), "y": self.y, "w": self.BIRD_W, "h": self.BIRD_H},
            "pipes": [
                {"x": float(p["x"]), "gap_top": float(p["height"]), "gap_bottom": float(p["bottom"]), "width": self.PIPE_W}
                for p in info["pipes"]
            ],
            "ground_y": float(info["base"]["y"]),
            "screen": {"w": self.SCREEN_W, "h": self.SCREEN_H},
        }

    def reset(self, seed):
        _, info = self.env.reset(seed=seed)
        return self.observation(info)

    def step(self, action):
        _, _, terminated, truncated, info = self.env.step(action)
        obs = self.observation(info)
        cause = None
        if terminated:
            if self.y < 0:
                cause = "ceiling"
            elif self.y + self.BIRD_H >= self.DEATH_Y:
                cause = "ground"
            else:
                cause = "pipe"
        return obs, int(info["score"]), terminated or truncated, cause


class FlappyBirdGym:
    """flappy-bird-gym 0.3.0 (Talendar): FlapPyBird's rules with pipes at 4 px a frame, the
    crash tested before the move and pipes that end 320 px above their gap. Its gym wrapper
    needs gym 0.18, which does not install on current Pythons, so the adapter drives the
    package's own game class (`envs/game_logic.py`, needs only pygame) as its wrapper does."""

    name = "flappy-bird-gym"
    SCREEN_W, SCREEN_H = 288, 512
    hints = {}

    def __init__(self):
        import importlib.util

        # Loading the module file directly skips the package's __init__ (which imports gym).
        package = importlib.util.find_spec("flappy_bird_gym")
        if package is None:
            raise RuntimeError("flappy-bird-gym is not installed (pip install --no-deps flappy-bird-gym==0.3.0)")
        path = os.path.join(package.submodule_search_locations[0], "envs", "game_logic.py")
        spec = importlib.util.spec_from_file_location("flappy_bird_gym_game_logic", path)
        self.logic = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(self.logic)

    def observation(self):
        g, m = self.game, self.logic
        pipes = [
            {"x": float(up["x"]), "gap_top": float(up["y"] + m.PIPE_HEIGHT), "gap_bottom": float(low["y"]), "width": m.PIPE_WIDTH}
            for up, low in zip(g.upper_pipes, g.lower_pipes)
            # Its new pipes appear at x = 298, 10 px past the screen's edge; the two it starts
            # with wait further out (x = 488, 632) and are shown once they come this close.
            if up["x"] < self.SCREEN_W + 50
        ]
        return {
            "bird": {"x": float(g.player_x), "y": float(g.player_y), "w": m.PLAYER_WIDTH, "h": m.PLAYER_HEIGHT},
            "pipes": pipes,
            "ground_y": float(g.base_y),
            "screen": {"w": self.SCREEN_W, "h": self.SCREEN_H},
        }

    def reset(self, seed):
        import random

        # The game draws its gaps from Python's global RNG, as its wrapper leaves it.
        random.seed(seed)
        self.game = self.logic.FlappyBirdLogic(screen_size=(self.SCREEN_W, self.SCREEN_H), pipe_gap_size=100)
        return self.observation()

    def step(self, action):
        alive = self.game.update_state(action)
        cause = None
        if not alive:
            g = self.game
            cause = "ground" if g.player_y + self.logic.PLAYER_HEIGHT >= g.base_y - 1 else "pipe"
        return self.observation(), int(self.game.score), not alive, cause


GAMES = {g.name: g for g in (GymnasiumFlappyBird, FlappyBirdEnv, FlappyBirdGym)}


class ProtocolBot:
    """A `pbbot serve --stdio` child process (the JSON-lines protocol any language can speak),
    in a version-2 session so that a game's death line and each death's cause reach the bot."""

    def __init__(self, command):
        self.proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        reply = self.ask({"type": "hello", "version": 2})
        if reply.get("actions") != ["idle", "flap"] or reply.get("version") != 2:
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

    def reset(self, seed, hints):
        self.ask({"type": "reset", "seed": seed, **hints})

    def act(self, obs):
        return self.ask({"type": "obs", **obs})["action"]

    def end(self, score, cause):
        self.ask({"type": "end", "score": score, **({"cause": cause} if cause else {})})

    def model(self):
        return self.ask({"type": "model"})["model"]

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


class InProcessBot:
    """`pbbot.Bot` in this process (the Python package: `pip install ./crates/python`)."""

    def __init__(self, **kwargs):
        import pbbot

        self.bot = pbbot.Bot(**kwargs)

    def reset(self, seed, hints):
        self.bot.reset(seed)
        self.death_y = hints.get("death_y")

    def act(self, obs):
        return self.bot.act(obs, death_y=self.death_y)

    def end(self, score, cause):
        self.bot.game_over(cause)

    def model(self):
        return None

    def close(self):
        pass


def play(bot, game, seed, max_score):
    obs = game.reset(seed)
    bot.reset(seed, game.hints)
    score = frames = 0
    while True:
        obs, score, over, cause = game.step(bot.act(obs))
        frames += 1
        if over or (max_score and score >= max_score):
            bot.end(score, cause)
            row = {"seed": seed, "score": score, "frames": frames}
            if cause:
                row["crash"] = cause
            return row


def run(bot, games, seed=0, max_score=0, agent="pb-uniform", budget="", game="flappy-bird-gymnasium", save=None):
    """Plays `games` games of `game` (game k seeded `seed + k`) with one bot, which keeps what
    it learned between games; the summary dict. `save`, if given, is called with the summary
    of the games so far after each game but the last (with `games_requested` set), so that a
    long session stopped early keeps the games it finished."""
    env = GAMES[game]()
    played = []
    for k in range(games):
        played.append(play(bot, env, seed + k, max_score))
        print(f"game {k}: score {played[-1]['score']} in {played[-1]['frames']} frames", file=sys.stderr)
        if save and k + 1 < games:
            save(summarize(played, bot.model(), agent, budget, game, max_score, games))
    model = bot.model()
    bot.close()
    return summarize(played, model, agent, budget, game, max_score, games)


def summarize(played, model, agent, budget, game, max_score, games):
    """The summary of the games `played` of a session of `games`."""
    scores = [g["score"] for g in played]
    summary = {
        "env": game,
        "agent": agent,
        "budget": budget,
        "max_score_cap": max_score or None,
        "games": list(played),
        "mean_score": statistics.mean(scores),
        "median_score": statistics.median(scores),
        "max_score": max(scores),
        "games_at_cap": sum(1 for x in scores if max_score and x >= max_score),
    }
    if len(played) < games:
        summary["games_requested"] = games
    if model is not None:
        summary["model"] = model
    return summary


def write_summary(path, summary):
    """Writes `summary` as JSON to `path` atomically (a temporary file, then a rename)."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(json.dumps(summary, indent=2))
    os.replace(tmp, path)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--game", choices=sorted(GAMES), default="flappy-bird-gymnasium", help="which Flappy Bird to play")
    p.add_argument("--pbbot", default="pbbot", help="path of the pbbot binary (protocol mode)")
    p.add_argument("--in-process", action="store_true", help="use the pbbot Python package instead of a child process")
    p.add_argument("--games", type=int, default=20)
    p.add_argument("--seed", type=int, default=0, help="game k uses seed + k")
    p.add_argument("--max-score", type=int, default=0, help="stop a game at this score (0: no cap)")
    p.add_argument("--budget-ms", type=float)
    p.add_argument("--budget-samples", type=int)
    p.add_argument("--agent", default="pb-uniform")
    p.add_argument("--out", help="write the JSON summary here too (after each game, so a stopped session keeps its games)")
    a = p.parse_args()
    if a.games < 1:
        p.error("--games must be at least 1")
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
    save = (lambda summary: write_summary(a.out, summary)) if a.out else None
    summary = run(bot, a.games, a.seed, a.max_score, a.agent, budget, a.game, save=save)
    if a.out:
        write_summary(a.out, summary)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
