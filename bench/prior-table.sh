#!/usr/bin/env bash
# Reproduces the PB-CNN vs PB-Uniform tables of docs/results.md: the same 20 seeded games for both
# agents and both planner modes. One JSON summary per row under results/prior/.
# Usage: bash bench/prior-table.sh [samples] [eps]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p pbbot
bin=target/release/pbbot
out=results/prior
mkdir -p "$out"
rows=("${@:-samples eps}")
run() { # name, then eval flags
  local name=$1; shift
  if [ ! -s "$out/$name.json" ]; then
    "$bin" eval --games 20 --seed 0 --json --out "$out/$name.json" "$@" >/dev/null
  fi
  echo "done $name" >&2
}
for row in ${rows[*]}; do
  case $row in
    samples)
      for mode in paper improved; do for n in 4 8 16 32 64 256; do for agent in pb-uniform pb-cnn; do
        run "$agent-$mode-n$n" --agent $agent --mode $mode --budget-samples $n --max-score 200
      done; done; done ;;
    eps)
      # Wall-clock rows cost ε ms per frame: capped at 30 pipes to fit a session.
      for mode in paper improved; do for e in 1.5 5 10; do for agent in pb-uniform pb-cnn; do
        run "$agent-$mode-eps$e-cap30" --agent $agent --mode $mode --budget-ms $e --max-score 30
      done; done; done ;;
  esac
done
