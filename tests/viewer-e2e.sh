#!/usr/bin/env bash
# End-to-end test of the web viewer in headless Chromium. Installs Debian's chromium and
# chromium-driver if they are missing (needs root or sudo and the Debian mirror).
set -euo pipefail
cd "$(dirname "$0")/.."
# With --install-only it only makes sure the browser is there (exit 1 if it cannot be).
if ! command -v chromedriver >/dev/null || ! command -v chromium >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq chromium chromium-driver >/dev/null || true
  command -v chromedriver >/dev/null && command -v chromium >/dev/null || {
    echo "cannot install chromium and chromium-driver" >&2; exit 1; }
fi
[ "${1:-}" = "--install-only" ] && exit 0
cargo build --release --locked -q
mkdir -p target/e2e
python3 tests/viewer_e2e.py target/release/pbbot target/e2e/viewer.png
