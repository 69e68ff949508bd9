#!/usr/bin/env bash
# End-to-end test of the Gymnasium bridge: installs flappy-bird-gymnasium in a virtual
# environment and plays a few seeded games of FlappyBird-v0 with pbbot over the protocol.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${BRIDGE_VENV:-target/bridge-venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q -r bridges/gymnasium/requirements.txt
cargo build --release -q -p pbbot
out=$(mktemp)
"$venv/bin/python" bridges/gymnasium/pbbot_bridge.py --pbbot target/release/pbbot \
  --games 3 --budget-samples 128 --max-score 10 --out "$out" >/dev/null
"$venv/bin/python" - "$out" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert len(s["games"]) == 3, s
assert all(g["frames"] > 0 for g in s["games"]), s
# The bot fits that game's physics online; it must pass pipes in it.
assert s["max_score"] >= 1, s
print(f"bridge: 3 games of FlappyBird-v0, scores {[g['score'] for g in s['games']]}")
PY
rm -f "$out"
