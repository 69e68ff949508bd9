#!/usr/bin/env bash
# End-to-end test of the bridge to Flappy Bird implementations from PyPI: installs them in a
# virtual environment and plays a few seeded games of each with pbbot over the protocol.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${BRIDGE_VENV:-target/bridge-venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q -r bridges/gymnasium/requirements.txt
"$venv/bin/pip" install -q --no-deps -r bridges/gymnasium/requirements-nodeps.txt
cargo build --release -q -p pbbot
out=$(mktemp)
trap 'rm -f "$out"' EXIT
# game, the flap model its fit must choose
for row in "flappy-bird-gymnasium set" "flappy-bird-env path" "flappy-bird-gym set"; do
  set -- $row
  "$venv/bin/python" bridges/gymnasium/pbbot_bridge.py --game "$1" --pbbot target/release/pbbot \
    --games 3 --budget-samples 128 --max-score 10 --out "$out" >/dev/null 2>&1
  "$venv/bin/python" - "$out" "$1" "$2" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
game, flap = sys.argv[2], sys.argv[3]
assert s["env"] == game and len(s["games"]) == 3, s
assert all(g["frames"] > 0 for g in s["games"]), s
# The bot fits each game's physics online; it must pass pipes in it, with the right flap model.
assert s["max_score"] >= 1, s
assert s["model"]["flap"]["kind"] == flap, s["model"]["flap"]
print(f"bridge: 3 games of {game}, scores {[g['score'] for g in s['games']]}, flap {flap}")
PY
done
