#!/usr/bin/env bash
# The general-physics table: PB-Uniform (improved planner) on the test-bed presets, 20 seeded
# games each (--seed 0), at N = 1024. Caps: 1000 pipes, except slow-wide, whose pipes are 200
# frames apart (5.4 default pipes each): 100 pipes there. Resumable: one JSON file per game
# under results/variants/<preset>-n<N>-cap<cap>/, kept once written.
# Usage: bash bench/variant-table.sh [PRESET ...]   (default: path-flap thrust slow-wide)
# Environment: GAMES (20), SAMPLES (1024), CAP (the caps above), PBBOT (target/release/pbbot); EPS=ms plays the
# wall-clock budget instead (rows <preset>-eps<ms>-cap<cap>; give each game a core);
# WORKERS=n WORKER=i plays only games k with k mod n = i, so n copies share the cores; copies
# may also share a row without it: each game is claimed by the run that plays it;
# FLAGS="..." adds planner flags to every game and TAG=name appends -name to the row
# (e.g. FLAGS="--viability true" TAG=viability).
# `python3 bench/long_games.py results/variants` prints the table.
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/claim.sh
bin=${PBBOT:-target/release/pbbot}
read -r -a flags <<< "${FLAGS:-}"
tag=${TAG:+-$TAG}
games=${GAMES:-20}
samples=${SAMPLES:-1024}
presets=("$@")
[ ${#presets[@]} -gt 0 ] || presets=(path-flap thrust slow-wide)
for preset in "${presets[@]}"; do
  cap=1000
  [ "$preset" = slow-wide ] && cap=100
  cap=${CAP:-$cap}
  if [ -n "${EPS:-}" ]; then
    budget=(--budget-ms "$EPS") dir=results/variants/$preset-eps$EPS-cap$cap$tag
  else
    budget=(--budget-samples "$samples") dir=results/variants/$preset-n$samples-cap$cap$tag
  fi
  mkdir -p "$dir"
  for ((k = ${WORKER:-0}; k < games; k += ${WORKERS:-1})); do
    file=$dir/game-$k.json
    [ -s "$file" ] && continue
    claim "$dir/.game-$k.claim" || continue
    echo "== $preset game $k"
    play_claimed "$dir/.game-$k.claim" "$bin" eval --preset "$preset" --agent pb-uniform \
      "${budget[@]}" --games 1 --first-game "$k" --seed 0 --max-score "$cap" --threads 1 \
      "${flags[@]}" --json --out "$file" >/dev/null
  done
done
