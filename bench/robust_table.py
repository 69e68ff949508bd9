"""Prints the README's noisy-physics table from results/robust/*-n*-cap*.json."""
import glob
import json
import os
import re
import sys

out = sys.argv[1] if len(sys.argv) > 1 else "results/robust"
print("| physics | changed fields | mean ± 95% CI | median | games at the cap | ms/decision |")
print("|---|---|---|---|---|---|")
for f in sorted(glob.glob(os.path.join(out, "*-n*-cap*.json"))):
    name = os.path.basename(f)
    m = re.match(r"(.+)-n(\d+)-cap(\d+)\.json$", name)
    if not m or name.startswith("abl-"):
        continue
    physics, cap = m.group(1), int(m.group(3))
    toml = os.path.join(out, physics + ".toml")
    fields = "none (dqn)"
    if os.path.exists(toml):
        fields = ", ".join(
            line.strip().replace(" = ", " ")
            for line in open(toml)
            if "=" in line and not line.startswith("#")
        )
    s = json.load(open(f))
    at_cap = sum(1 for g in s["games"] if g["score"] >= cap)
    print(
        f"| {physics} | {fields} | {s['mean_score']:.1f} ± {s['ci95']:.1f} | {s['median_score']:.0f} | "
        f"{at_cap}/{len(s['games'])} | {s['mean_decision_ms']:.2f} |"
    )
