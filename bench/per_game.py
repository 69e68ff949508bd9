"""One-file-per-game runs: `pbbot eval --games 1 --first-game k --json --out DIR/game-k.json`.

The long rows (10,000 pipes, the robustness and variant tables) are played one game per file so
they can be stopped, resumed and split across cores; `merged` turns such files back into the
summary a single `pbbot eval` of those games prints, so every table reads one form.
"""
import glob
import json
import os
import re
import statistics

# Two-sided 95% Student t quantiles for 1..30 degrees of freedom: the table of
# `experiment::stats::t95`, with its interpolation to 60 and 1.96 beyond.
T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
       2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
       2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t95(df):
    """The 95% t quantile for `df` degrees of freedom, as `pbbot eval` uses."""
    if df <= 30:
        return T95[df - 1]
    if df <= 60:
        return 2.000 + (2.042 - 2.000) * (60 - df) / 30
    return 1.96


def game_files(directory):
    """DIR/game-k.json in order of k (so game-10 follows game-9)."""
    def k(path):
        return int(re.search(r"game-(\d+)\.json$", path).group(1))

    return sorted(glob.glob(os.path.join(directory, "game-*.json")), key=k)


def merged(files):
    """One summary from one-game `eval --json` files, as a single eval of those games gives:
    mean, 95% CI, median, crash counts, and decision and prior times weighted by each game's
    frames (the combined eval averages over decisions)."""
    runs = []
    for path in files:
        with open(path) as f:
            runs.append(json.load(f))
    games = [g for r in runs for g in r["games"]]
    scores = [g["score"] for g in games]
    n = len(scores)
    ci = t95(n - 1) * statistics.stdev(scores) / n**0.5 if n > 1 else 0.0
    crashes = {}
    for g in games:
        if g.get("crash"):
            crashes[g["crash"]] = crashes.get(g["crash"], 0) + 1
    frames = max(1, sum(g["frames"] for g in games))

    def per_frame(key):
        return sum(r[key] * sum(g["frames"] for g in r["games"]) for r in runs) / frames

    return {
        "agent": runs[0]["agent"],
        "budget": runs[0].get("budget", "-"),
        "games": games,
        "mean_score": statistics.mean(scores),
        "ci95": ci,
        "median_score": statistics.median(scores),
        "crashes": crashes,
        "mean_decision_ms": per_frame("mean_decision_ms"),
        "mean_prior_ms": per_frame("mean_prior_ms"),
    }
