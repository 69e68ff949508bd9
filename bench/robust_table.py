"""Prints the README's noisy-physics tables from results/robust/*-n*-cap*.json, or from the
one-file-per-game directories `PER_GAME=1 bash bench/robust-table.sh` writes (a directory row
is printed once all its games are in, and only if no combined file of that name exists).

Usage: python3 bench/robust_table.py [DIR] [table|ablation] [GAMES]
"""
import glob
import json
import os
import re
import statistics
import sys


def fields_of(physics, out):
    toml = os.path.join(out, physics + ".toml")
    if not os.path.exists(toml):
        return "none (dqn)"
    return ", ".join(
        line.strip().replace(" = ", " ")
        for line in open(toml)
        if "=" in line and not line.startswith("#")
    )


def row(s, cap):
    at_cap = sum(1 for g in s["games"] if g["score"] >= cap)
    crashes = ", ".join(f"{k} {v}" for k, v in sorted(s.get("crashes", {}).items())) or "none"
    return (
        f"{s['mean_score']:.1f} ± {s['ci95']:.1f} | {s['median_score']:.0f} | "
        f"{at_cap}/{len(s['games'])} | {crashes} | {s['mean_decision_ms']:.2f}"
    )



# Two-sided 95% Student t quantiles for 1..30 degrees of freedom (as `pbbot eval` uses).
T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
       2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
       2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def merged(files):
    """One summary from one-game `eval --json` files, as a single eval of those games gives."""
    runs = [json.load(open(f)) for f in files]
    games = [g for r in runs for g in r["games"]]
    scores = [g["score"] for g in games]
    n = len(scores)
    mean = statistics.mean(scores)
    ci = T95[min(n - 1, len(T95)) - 1] * statistics.stdev(scores) / n**0.5 if n > 1 else 0.0
    crashes = {}
    for g in games:
        if g.get("crash"):
            crashes[g["crash"]] = crashes.get(g["crash"], 0) + 1
    # Decision time weighted by each game's frames, as the combined eval weights decisions.
    frames = sum(g["frames"] for g in games)
    ms = sum(r["mean_decision_ms"] * sum(g["frames"] for g in r["games"]) for r in runs) / frames
    return {"games": games, "mean_score": mean, "ci95": ci, "median_score": statistics.median(scores),
            "crashes": crashes, "mean_decision_ms": ms}


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "results/robust"
    what = sys.argv[2] if len(sys.argv) > 2 else "table"
    games = int(sys.argv[3]) if len(sys.argv) > 3 else 20


    rows = []
    for f in sorted(glob.glob(os.path.join(out, "*-n*-cap*.json"))):
        m = re.match(r"(.+)-n(\d+)-cap(\d+)\.json$", os.path.basename(f))
        if not m or m.group(1).startswith("abl-") != (what == "ablation"):
            continue
        rows.append((m.group(1), int(m.group(2)), int(m.group(3)), json.load(open(f))))
    have = {(name, n, cap) for name, n, cap, _ in rows}
    for d in sorted(glob.glob(os.path.join(out, "*-n*-cap*/"))):
        m = re.match(r"(.+)-n(\d+)-cap(\d+)$", os.path.basename(d.rstrip("/")))
        files = sorted(glob.glob(os.path.join(d, "game-*.json")))
        if not m or len(files) < games or m.group(1).startswith("abl-") != (what == "ablation"):
            continue
        key = (m.group(1), int(m.group(2)), int(m.group(3)))
        if key not in have:
            rows.append((*key, merged(files)))

    if what == "ablation":
        print("| row | N | cap | mean ± 95% CI | median | games at the cap | crashes | ms/decision |")
        print("|---|---|---|---|---|---|---|---|")
        for name, n, cap, s in rows:
            print(f"| {name[4:]} | {n} | {cap} | {row(s, cap)} |")
    else:
        print(
            "| physics | changed fields | N | cap | mean ± 95% CI | median | games at the cap "
            "| crashes | ms/decision |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        for name, n, cap, s in sorted(rows, key=lambda r: (r[0], r[1], r[2])):
            print(f"| {name} | {fields_of(name, out)} | {n} | {cap} | {row(s, cap)} |")


if __name__ == "__main__":
    main()
