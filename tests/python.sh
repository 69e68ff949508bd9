#!/usr/bin/env bash
# The Python package end to end: builds and installs it with pip from this checkout (maturin as
# the PEP 517 backend) into a fresh virtual environment, then runs its pytest suite, which
# compares seeded games with the CLI and plays flappy-bird-gymnasium in-process.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=$(realpath -m "${PYTHON_VENV:-target/python-venv}")
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q --upgrade pip
"$venv/bin/pip" install -q "./crates/python[test]"
cargo build --release -q -p pbbot
cd "$venv"  # import the installed package, not the source folder
PBBOT_BINARY="$OLDPWD/target/release/pbbot" "$venv/bin/python" -m pytest -q -p no:cacheprovider "$OLDPWD/crates/python/tests"
