"""Prints a table of one-file-per-game runs: DIR/<row>-cap<cap>[-<tag>]/game-<k>.json (in
docs/results.md: the 10,000-pipe table from results/long, the general-physics table from
results/variants).
A row may be incomplete (a long run resumes later): it says how many games it has.

Usage: python3 bench/long_games.py [DIR]
"""
import glob
import os
import re
import sys

from per_game import game_files, merged


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "results/long"
    print("| row | agent | budget | cap | games played | games at the cap | median | crashes (pipe: score) | ms/decision |")
    print("|---|---|---|---|---|---|---|---|---|")
    for d in sorted(glob.glob(os.path.join(out, "*-cap*"))):
        # A row may carry a tag after its cap (bench/variant-table.sh's TAG): <row>-cap<cap>-<tag>.
        m = re.match(r"(.+)-cap(\d+)(-[^/]+)?$", os.path.basename(d))
        files = game_files(d)
        if not m or not files:
            continue
        cap = int(m.group(2))
        s = merged(files)
        games = s["games"]
        at_cap = sum(1 for g in games if g["score"] >= cap)
        crashes = ", ".join(f"{g['crash']}: {g['score']}" for g in games if g.get("crash")) or "none"
        ms = s["mean_decision_ms"] + s["mean_prior_ms"]
        print(
            f"| {m.group(1)}{m.group(3) or ''} | {s['agent']} | {s['budget']} | {cap} | {len(games)} | "
            f"{at_cap}/{len(games)} | {s['median_score']:.0f} | {crashes} | {ms:.2f} |"
        )


if __name__ == "__main__":
    main()
