#!/usr/bin/env bash
# The robustness table: PB-Uniform (improved planner) on noisy and changed physics, 20 seeded
# games each at N = 1024, capped at 1000 pipes. Resumable: results that exist are kept.
# `ablation` instead: each robustness option of the improved planner switched off in turn, on
# the noisy-flap and noisy-gravity physics (20 games, N = 256, capped at 300 pipes; NOISES
# picks the physics).
# Usage: bash bench/robust-table.sh [table|ablation] [PBBOT_BINARY]
# Environment: GAMES, CAP, SAMPLES; ONLY="name ..." runs just those rows (e.g. "flap-noise");
# THREADS=n plays n games at a time (default: all cores; results do not depend on it);
# PER_GAME=1 writes one file per game instead (resumable; WORKERS=n WORKER=i split a row, and
# runs on several cores may share a row: each game is claimed by the run that plays it).
# OUT_DIR=dir writes the rows there instead of results/robust (the physics files are still read
# from results/robust), so a planner's rows can sit beside another's; FLAGS="..." adds planner
# flags to every game (e.g. FLAGS="--viability true"). EPS=ms plays under a wall-clock budget of
# that many ms a decision instead of SAMPLES (rows NAME-epsMS-capC; one game per core at most).
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/claim.sh
what=${1:-table}
bin=${2:-target/release/pbbot}
out=results/robust
rows=${OUT_DIR:-$out}
read -r -a flags <<< "${FLAGS:-}"
games=${GAMES:-20}
cap=${CAP:-1000}
samples=${SAMPLES:-1024}
budget=(--budget-samples "$samples") tag=n$samples
only=${ONLY:-}
threads=()
[ -n "${THREADS:-}" ] && threads=(--threads "$THREADS")
run() {
  local name=$1; shift
  if [ -n "$only" ] && [[ " $only " != *" $name "* ]]; then return; fi
  mkdir -p "$rows"
  local file="$rows/$name-$tag-cap$cap.json"
  [ -s "$file" ] && { echo "have $file"; return; }
  if [ -n "${PER_GAME:-}" ]; then
    # One file per game in $rows/NAME-nN-capC/, so a long row can be stopped and resumed or
    # split across cores (WORKERS=n WORKER=i); robust_table.py reads either form.
    local dir="$rows/$name-$tag-cap$cap"
    mkdir -p "$dir"
    for ((k = ${WORKER:-0}; k < games; k += ${WORKERS:-1})); do
      [ -s "$dir/game-$k.json" ] && continue
      claim "$dir/.game-$k.claim" || continue
      echo "== $name game $k"
      play_claimed "$dir/.game-$k.claim" "$bin" eval --agent pb-uniform "${budget[@]}" \
        --games 1 --first-game "$k" --seed 0 --max-score "$cap" --threads 1 "$@" "${flags[@]}" \
        --json --out "$dir/game-$k.json" >/dev/null
    done
    return
  fi
  echo "== $name"
  "$bin" eval --agent pb-uniform "${budget[@]}" --games "$games" --seed 0 \
    --max-score "$cap" "${threads[@]}" "$@" "${flags[@]}" --json --out "$file"
}
if [ "$what" = ablation ]; then
  samples=${SAMPLES:-256} cap=${CAP:-300}
  budget=(--budget-samples "$samples") tag=n$samples
  for noise in ${NOISES:-flap-noise gravity-noise}; do
    p="--physics $out/$noise.toml"
    run "abl-$noise-improved" $p
    run "abl-$noise-open-loop" $p --pilot 0
    run "abl-$noise-clearance-3" $p --clearance 3
    run "abl-$noise-no-clearance" $p --clearance 0
    run "abl-$noise-sampled-impulses" $p --impulses sampled
    run "abl-$noise-draw-unseen" $p --unseen draw
    run "abl-$noise-no-refine" $p --refine 0
    run "abl-$noise-no-carry" $p --carry 0
    run "abl-$noise-quantile" $p --decision quantile
    run "abl-$noise-rate" $p --decision rate
  done
  exit 0
fi
if [ -n "${EPS:-}" ]; then
  budget=(--budget-ms "$EPS") tag=eps$EPS
fi
run dqn
for physics in "$out"/*.toml; do
  run "$(basename "$physics" .toml)" --physics "$physics"
done
