#!/usr/bin/env bash
# A quick before/after screen of a planner change: PB-Uniform at N = 256, 10 seeded games
# (--seed 3, not the tables' games), capped at 200 pipes, on the noisy and changed physics
# files, the fast-narrow file and four presets; one JSON per world under OUT, resumable.
# About 10 minutes a binary on one core. Run it for the binaries before and after a change
# and compare the `games` fields (sample budgets: the same binary plays the same games).
# Usage: bash bench/change-screen.sh PBBOT_BINARY OUT [PLANNER_FLAG ...]
# (flags such as `--viability true` screen a named option against the default).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:?usage: change-screen.sh PBBOT_BINARY OUT}
out=${2:?usage: change-screen.sh PBBOT_BINARY OUT}
flags=("${@:3}")
mkdir -p "$out"
worlds=(physics:flap-noise physics:gravity-noise physics:fast-narrow physics:mixed
  preset:flappy-classic preset:thrust preset:path-flap preset:dqn physics:heavy
  physics:random-0-0)
for world in "${worlds[@]}"; do
  kind=${world%%:*} name=${world#*:}
  file=$out/$name.json
  [ -s "$file" ] && continue
  if [ "$kind" = preset ]; then where=(--preset "$name"); else where=(--physics "results/robust/$name.toml"); fi
  echo "== $name"
  "$bin" eval --agent pb-uniform --budget-samples 256 --games 10 --seed 3 --max-score 200 \
    --threads 1 "${where[@]}" "${flags[@]}" --json --out "$file" >/dev/null
done
