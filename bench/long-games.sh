#!/usr/bin/env bash
# The 10,000-pipe table: 20 seeded games (--seed 0) per agent on the dqn rules, capped at
# 10,000 pipes, one JSON file per game so a run can be stopped and resumed (or split across
# machines) and games already played are kept. `python3 bench/long_games.py` prints the table.
# Usage: bash bench/long-games.sh [ROW ...] with rows uniform-n256, cnn-n32, uniform-eps1.5
# (default: all), uniform-n32 (the CNN row's budget without the CNN), cnn-n32-viability
# uniform-n256-viability and uniform-eps1.5-viability (those rows with `--viability true`).
# Environment: GAMES (20), CAP (10000), PBBOT (target/release/pbbot), LIST (game indices to
# play instead of all, e.g. "2 9 15").
# The ε row is a wall-clock budget: run it on an otherwise idle machine, one game per core.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${PBBOT:-target/release/pbbot}
games=${GAMES:-20}
cap=${CAP:-10000}
rows=("$@")
[ ${#rows[@]} -gt 0 ] || rows=(uniform-n256 cnn-n32 uniform-eps1.5)
for row in "${rows[@]}"; do
  case $row in
    uniform-n256) agent=(--agent pb-uniform --budget-samples 256) ;;
    cnn-n32) agent=(--agent pb-cnn --budget-samples 32 --prior models/prior-default.safetensors) ;;
    cnn-n32-viability) agent=(--agent pb-cnn --budget-samples 32 --prior models/prior-default.safetensors --viability true) ;;
    uniform-n32) agent=(--agent pb-uniform --budget-samples 32) ;;
    uniform-n256-viability) agent=(--agent pb-uniform --budget-samples 256 --viability true) ;;
    uniform-eps1.5) agent=(--agent pb-uniform --budget-ms 1.5) ;;
    uniform-eps1.5-viability) agent=(--agent pb-uniform --budget-ms 1.5 --viability true) ;;
    *) echo "unknown row $row" >&2; exit 2 ;;
  esac
  dir=results/long/$row-cap$cap
  mkdir -p "$dir"
  if [ -n "${LIST:-}" ]; then
    read -r -a list <<<"$LIST"
  else
    list=()
    for ((k = ${WORKER:-0}; k < games; k += ${WORKERS:-1})); do list+=("$k"); done
  fi
  for k in "${list[@]}"; do
    file=$dir/game-$k.json
    [ -s "$file" ] && continue
    echo "== $row game $k"
    "$bin" eval "${agent[@]}" --games 1 --first-game "$k" --seed 0 --max-score "$cap" \
      --threads 1 --json --out "$file" >/dev/null
  done
done
