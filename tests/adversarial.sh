#!/usr/bin/env bash
# Hostile clients against the servers of the release binary (tests/adversarial.py).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -q
python3 tests/adversarial.py target/release/pbbot
