#!/usr/bin/env bash
# A screen of physics nobody chose: COUNT files drawn by bench/random_physics.py --seed SEED
# (the robustness issue's ranges and noises) into results/robust/screen-SEED/, GAMES seeded
# games (--seed 7, so not the table's games) of PB-Uniform at N = SAMPLES on each, capped at
# CAP pipes; one JSON per file, resumable. Cheaper than the table (5 games at cap 200 took
# 3-10 minutes a file here, one core each), it finds physics worth a full row.
# Usage: bash bench/robust-screen.sh [PBBOT_BINARY]
# KINDS=variants draws the general-physics issue's classes too (the flap's kind, the ceiling,
# the frame rate; see random_physics.py) into results/robust/variant-screen-SEED/ instead.
# Environment: SEED (1), COUNT (12), GAMES (5), CAP (200), SAMPLES (1024); WORKERS=n
# WORKER=i split the files across processes (one core each); FLAGS="..." adds planner flags to
# every game and TAG=name writes that screen's results to results/robust/screen-SEED/TAG/
# instead, beside the default's (the physics files stay in screen-SEED/).
# `python3 bench/robust_table.py results/robust/screen-SEED table GAMES` prints the table, with
# each world's room.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/pbbot}
seed=${SEED:-1}
samples=${SAMPLES:-1024}
cap=${CAP:-200}
kinds=${KINDS:-physics}
case $kinds in
  physics) out=results/robust/screen-$seed prefix=random ;;
  variants) out=results/robust/variant-screen-$seed prefix=variant ;;
  *) echo "robust-screen.sh: KINDS must be physics or variants, not \`$kinds\`" >&2; exit 2 ;;
esac
read -r -a flags <<< "${FLAGS:-}"
results=$out${TAG:+/$TAG}
mkdir -p "$out" "$results"
python3 bench/random_physics.py --seed "$seed" --count "${COUNT:-12}" --kinds "$kinds" \
  --out "$out" >/dev/null
# The room each world leaves a perfect player (`pbbot room`): `none` marks a world no one can
# pass, whose losses say nothing about the bot.
for physics in "$out"/$prefix-*.toml; do
  room=${physics%.toml}.room.json
  if [ ! -s "$room" ]; then
    # Each worker its own temp file: workers started together may both compute a room.
    "$bin" room --physics "$physics" --json > "$room.tmp.$$" && mv -f "$room.tmp.$$" "$room"
  fi
done
i=0
for physics in "$out"/$prefix-*.toml; do
  if ((i % ${WORKERS:-1} == ${WORKER:-0})); then
    file=$results/$(basename "$physics" .toml)-n$samples-cap$cap.json
    if [ ! -s "$file" ]; then
      echo "== $(basename "$physics" .toml)"
      "$bin" eval --agent pb-uniform --budget-samples "$samples" --games "${GAMES:-5}" \
        --seed 7 --max-score "$cap" --threads 1 --physics "$physics" "${flags[@]}" --json \
        --out "$file" >/dev/null
    fi
  fi
  i=$((i + 1))
done
