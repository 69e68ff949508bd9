#!/usr/bin/env python3
"""Prints the result tables of docs/results.md (Markdown) from the JSON summaries under results/."""
import json
import sys

# The results folder; main() sets it from the command line.
root = "results"


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        return None


def cell(s):
    return f"{s['mean_score']:.1f} ± {s['ci95']:.1f}"


def planner_table():
    print("| mode | budget | score cap | mean ± 95% CI | median | max | ms/decision | plans/decision | survivor rate |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = [("eps1.5", "ε = 1.5 ms", 1000)] + [(f"eps{e}-cap20", f"ε = {e} ms", 20) for e in (5, 10, 20, 40)]
    rows += [(f"n{n}", f"N = {n}", 1000) for n in (16, 64, 256, 1024)]
    for mode in ("paper", "improved"):
        for key, label, cap in rows:
            s = load(f"{root}/planner/{mode}-{key}.json")
            if s:
                print(f"| {mode} | {label} | {cap} | {cell(s)} | {s['median_score']:.0f} | {s['max_score']} | "
                      f"{s['mean_decision_ms']:.3f} | {s['mean_samples_per_decision']:.0f} | {100 * s['mean_survivor_rate']:.2f}% |")


def ablation_table():
    print("| variant (N = 256, cap 1000) | mean ± 95% CI | median | games at cap |")
    print("|---|---|---|---|")
    names = {
        "abl-paper": "paper (Algorithm 1 as printed)",
        "abl-paper+normalized": "paper + normalised α update",
        "abl-paper+rate": "paper + survival-rate decision",
        "abl-paper+longest": "paper + longest-survival fallback",
        "abl-paper+paired": "paper + common random numbers (paired first actions)",
        "abl-improved": "**improved** (all of the below)",
        "abl-improved-raw-alpha": "improved − normalised α (raw counts)",
        "abl-improved-count": "improved − rate decision (raw counts)",
        "abl-improved-idle-fallback": "improved − longest fallback (do nothing)",
        "abl-improved-no-paired": "improved − common random numbers",
        "abl-improved-no-warm": "improved − warm start",
        "abl-improved-c20": "improved with c = 20 instead of 60",
        "abl-improved-c20-no-warm": "improved with c = 20, no warm start",
    }
    for key, label in names.items():
        s = load(f"{root}/planner/{key}.json")
        if s:
            at_cap = sum(1 for g in s["games"] if g["score"] >= 1000)
            print(f"| {label} | {cell(s)} | {s['median_score']:.0f} | {at_cap}/{len(s['games'])} |")


def prior_table():
    print("| budget | paper: PB-Uniform | paper: PB-CNN | improved: PB-Uniform | improved: PB-CNN | survivor rate U → CNN (paper) | CNN ms/decision |")
    print("|---|---|---|---|---|---|---|")
    keys = [(f"n{n}", f"N = {n} (cap 200)") for n in (4, 8, 16, 32, 64, 256)]
    keys += [(f"eps{e}-cap30", f"ε = {e} ms (cap 30)") for e in (1.5, 5, 10)]
    for key, label in keys:
        r = {(a, m): load(f"{root}/prior/{a}-{m}-{key}.json") for a in ("pb-uniform", "pb-cnn") for m in ("paper", "improved")}
        if not any(r.values()):
            continue

        def c(a, m, r=r):
            return cell(r[(a, m)]) if r[(a, m)] else "–"

        u, n = r[("pb-uniform", "paper")], r[("pb-cnn", "paper")]
        surv = f"{100 * u['mean_survivor_rate']:.1f}% → {100 * n['mean_survivor_rate']:.1f}%" if u and n else "–"
        ms = f"{n['mean_prior_ms']:.2f}" if n else "–"
        print(f"| {label} | {c('pb-uniform', 'paper')} | {c('pb-cnn', 'paper')} | {c('pb-uniform', 'improved')} | "
              f"{c('pb-cnn', 'improved')} | {surv} | {ms} |")


def main():
    global root
    root = sys.argv[1] if len(sys.argv) > 1 else "results"
    section = sys.argv[2] if len(sys.argv) > 2 else "all"
    if section in ("all", "planner"):
        planner_table()
        print()
    if section in ("all", "ablation"):
        ablation_table()
        print()
    if section in ("all", "prior"):
        prior_table()


if __name__ == "__main__":
    main()
