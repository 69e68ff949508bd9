#!/usr/bin/env bash
# Reproduces the planner tables of docs/results.md: PB-Uniform in both modes over 20 seeded games.
# Writes one JSON summary per row under results/planner/ and prints Markdown tables.
# Usage: bash bench/planner-table.sh [rows...]   rows: samples eps eps-long ablation (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p pbbot
bin=target/release/pbbot
out=results/planner
mkdir -p "$out"
games=20
rows=("${@:-eps eps-long samples ablation}")
run() { # name, then eval flags
  local name=$1; shift
  if [ ! -s "$out/$name.json" ]; then
    "$bin" eval --games "$games" --seed 0 --json --out "$out/$name.json" "$@" >/dev/null
  fi
  echo "done $name" >&2
}
for row in ${rows[*]}; do
  case $row in
    samples)
      for mode in paper improved; do for n in 16 64 256 1024; do
        run "$mode-n$n" --mode $mode --budget-samples $n --max-score 1000
      done; done ;;
    eps)
      for mode in paper improved; do
        run "$mode-eps1.5" --mode $mode --budget-ms 1.5 --max-score 1000
      done ;;
    eps-long)
      # Longer budgets cost ε ms per frame: capped at 20 pipes to fit a session.
      for mode in paper improved; do for e in 5 10 20 40; do
        run "$mode-eps$e-cap20" --mode $mode --budget-ms $e --max-score 20
      done; done ;;
    ablation)
      a="--budget-samples 256 --max-score 1000"
      run abl-paper --mode paper $a
      run abl-paper+normalized --mode paper --alpha-update normalized $a
      run abl-paper+longest --mode paper --fallback longest $a
      run abl-paper+rate --mode paper --decision rate $a
      run abl-paper+paired --mode paper --paired true $a
      run abl-improved-no-paired --mode improved --paired false $a
      run abl-improved-idle-fallback --mode improved --fallback idle $a
      run abl-improved-raw-alpha --mode improved --alpha-update raw $a
      run abl-improved-count --mode improved --decision count $a
      run abl-improved-no-carry --mode improved --carry 0 $a
      run abl-improved-c20 --mode improved --horizon 20 $a
      run abl-improved-c20-no-carry --mode improved --horizon 20 --carry 0 $a
      run abl-improved --mode improved $a ;;
  esac
done
python3 - "$out" <<'PY'
import json, sys, glob, os
out = sys.argv[1]
print("| row | mode | budget | mean ± 95% CI | median | max | ms/decision | samples/decision | survivor rate |")
print("|---|---|---|---|---|---|---|---|---|")
for f in sorted(glob.glob(os.path.join(out, "*.json"))):
    s = json.load(open(f))
    print(f"| {os.path.basename(f)[:-5]} | {s.get('mode','-')} | {s.get('budget','-')} | {s['mean_score']:.1f} ± {s['ci95']:.1f} | "
          f"{s['median_score']:.1f} | {s['max_score']} | {s['mean_decision_ms']:.3f} | {s['mean_samples_per_decision']:.0f} | "
          f"{100*s['mean_survivor_rate']:.1f}% |")
PY
