"""Prints the noisy-physics tables of docs/results.md from results/robust/*-n*-cap*.json, or from the
one-file-per-game directories `PER_GAME=1 bash bench/robust-table.sh` writes (a directory row
is printed once all its games are in, and only if no combined file of that name exists). Rows
played under a wall-clock budget (`EPS=ms`, `NAME-epsMS-capC`) show their budget as `ε=MS`.
With a BASELINE directory of the same per-game rows (a replay of them on an older build), a last
column counts the games that replay the baseline's to every digit: the same game record (score,
frames, crash) and the same mean survivor rate. Wall-clock rows do not replay, so theirs is `-`.

Where the physics files have the `NAME.room.json` of `pbbot room --json` beside them (the screens
write them), a column gives each world's room: the widest margin a perfect player keeps from
the pipes, noise aside, or `none` where no one can pass.

Usage: python3 bench/robust_table.py [DIR] [table|ablation] [GAMES] [BASELINE]
"""
import glob
import json
import os
import re
import sys

from per_game import game_files, merged

# A row's name: physics, budget (nN samples or epsMS), cap.
ROW = r"(.+)-(n\d+|eps[\d.]+)-cap(\d+)"


def budget(tag):
    """The budget column: the sample count N, or `ε=MS` for a wall-clock row."""
    return tag[1:] if tag.startswith("n") else f"ε={tag[3:]}"


def row_order(r):
    """Rows of one physics file: sample budgets by N, then wall-clock budgets by ε."""
    name, budget_text, cap = r[0], r[1], r[2]
    return (name, budget_text.startswith("ε"), float(budget_text.lstrip("ε=")), cap)


def physics_file(physics, out):
    """The physics file a row was played on, or None for the preset's own rules."""
    # A row directory such as results/robust/planner-<commit>/ holds results only: its
    # physics files are those of results/robust, and a tagged screen's
    # (results/robust/screen-SEED/TAG/) those of its screen.
    candidates = [
        os.path.join(out, physics + ".toml"),
        os.path.join(os.path.dirname(os.path.normpath(out)), physics + ".toml"),
        os.path.join("results", "robust", physics + ".toml"),
    ]
    return next((c for c in candidates if os.path.exists(c)), None)


def room_of(physics, out):
    """`pbbot room`'s margin for a row's physics (`none`: no one can pass), or None if not
    measured."""
    toml = physics_file(physics, out)
    path = toml and toml[: -len(".toml")] + ".room.json"
    if not path or not os.path.exists(path):
        return None
    with open(path) as f:
        margin = json.load(f)["margin"]
    return "none" if margin is None else f"{margin:.1f} px"


def fields_of(physics, out):
    toml = physics_file(physics, out)
    if toml is None:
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


def same_games(row_dir, baseline):
    """`k/n`: of the n games in `row_dir` that `baseline` has a file of, how many are the same
    game (record and mean survivor rate equal, which a different decision anywhere would
    change); `-` where the baseline has none of them."""
    same = total = 0
    for path in game_files(row_dir):
        twin = os.path.join(baseline, os.path.basename(os.path.normpath(row_dir)),
                            os.path.basename(path))
        if not os.path.exists(twin):
            continue
        with open(path) as f, open(twin) as g:
            new, old = json.load(f), json.load(g)
        total += 1
        same += (new["games"] == old["games"]
                 and new.get("mean_survivor_rate") == old.get("mean_survivor_rate"))
    return f"{same}/{total}" if total else "-"


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "results/robust"
    what = sys.argv[2] if len(sys.argv) > 2 else "table"
    games = int(sys.argv[3]) if len(sys.argv) > 3 else 20
    baseline = sys.argv[4] if len(sys.argv) > 4 else None

    rows = []
    for f in sorted(glob.glob(os.path.join(out, "*-cap*.json"))):
        m = re.match(ROW + r"\.json$", os.path.basename(f))
        if not m or m.group(1).startswith("abl-") != (what == "ablation"):
            continue
        rows.append((m.group(1), budget(m.group(2)), int(m.group(3)), json.load(open(f))))
    have = {(name, n, cap) for name, n, cap, _ in rows}
    dirs = {}
    for d in sorted(glob.glob(os.path.join(out, "*-cap*/"))):
        m = re.match(ROW + "$", os.path.basename(d.rstrip("/")))
        files = game_files(d)
        if not m or len(files) < games or m.group(1).startswith("abl-") != (what == "ablation"):
            continue
        key = (m.group(1), budget(m.group(2)), int(m.group(3)))
        if key not in have:
            rows.append((*key, merged(files)))
            dirs[key] = d

    if what == "ablation":
        print("| row | budget | cap | mean ± 95% CI | median | games at the cap | crashes | ms/decision |")
        print("|---|---|---|---|---|---|---|---|")
        for name, n, cap, s in rows:
            print(f"| {name[4:]} | {n} | {cap} | {row(s, cap)} |")
    else:
        rooms = {name: room_of(name, out) for name, _, _, _ in rows}
        with_room = any(r is not None for r in rooms.values())
        extra = (" room |" if with_room else "") + (
            f" games as in {os.path.normpath(baseline)} |" if baseline else ""
        )
        print(
            "| physics | changed fields | budget | cap | mean ± 95% CI | median | games at the cap "
            "| crashes | ms/decision |" + extra
        )
        print("|---|---|---|---|---|---|---|---|---|" + "---|" * extra.count("|"))
        for name, n, cap, s in sorted(rows, key=row_order):
            line = f"| {name} | {fields_of(name, out)} | {n} | {cap} | {row(s, cap)} |"
            if with_room:
                line += f" {rooms[name] or '-'} |"
            if baseline:
                d = dirs.get((name, n, cap))
                replays = d and not n.startswith("ε")
                line += f" {same_games(d, baseline) if replays else '-'} |"
            print(line)


if __name__ == "__main__":
    main()
