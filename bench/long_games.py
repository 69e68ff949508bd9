"""Prints a table of one-file-per-game runs: DIR/<row>-cap<cap>/game-<k>.json (the README's
10,000-pipe table from results/long, the general-physics table from results/variants).

Usage: python3 bench/long_games.py [DIR]
"""
import glob
import json
import os
import re
import statistics
import sys


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "results/long"
    print("| row | agent | budget | cap | games played | games at the cap | median | crashes (pipe: score) | ms/decision |")
    print("|---|---|---|---|---|---|---|---|---|")
    for d in sorted(glob.glob(os.path.join(out, "*-cap*"))):
        m = re.match(r"(.+)-cap(\d+)$", os.path.basename(d))
        if not m:
            continue
        cap = int(m.group(2))
        runs = [json.load(open(f)) for f in sorted(glob.glob(os.path.join(d, "game-*.json")))]
        if not runs:
            continue
        games = [g for r in runs for g in r["games"]]
        scores = [g["score"] for g in games]
        at_cap = sum(1 for s in scores if s >= cap)
        crashes = ", ".join(f"{g['crash']}: {g['score']}" for g in games if g.get("crash")) or "none"
        ms = statistics.mean(r["mean_decision_ms"] + r["mean_prior_ms"] for r in runs)
        print(
            f"| {m.group(1)} | {runs[0]['agent']} | {runs[0].get('budget', '-')} | {cap} | {len(games)} | "
            f"{at_cap}/{len(games)} | {statistics.median(scores):.0f} | {crashes} | {ms:.2f} |"
        )


if __name__ == "__main__":
    main()
