#!/usr/bin/env bash
# bench/claim.sh: runs sharing a row's folder never play a game twice, and a dead run's game
# is taken over. A run is stopped the way bench scripts are (TERM to the script) while its
# game plays; the game must keep its claim until it ends.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=$(mktemp -d)
trap 'kill "${run:-}" "${game:-}" 2>/dev/null || true; rm -rf "$dir"' EXIT
source bench/claim.sh
fail() { echo "claim test: $*" >&2; exit 1; }

# Another process's live claim holds; a claim whose process is gone is taken over.
sleep 30 & holder=$!
echo "$holder" > "$dir/live.claim"
! claim "$dir/live.claim" || fail "took a live process's claim"
kill "$holder"; wait "$holder" 2>/dev/null || true
claim "$dir/live.claim" || fail "did not take over a dead process's claim"
[ "$(cat "$dir/live.claim")" = $$ ] || fail "a taken-over claim does not name this run"

# A run that claims a game and plays it, then is stopped mid-game.
cat > "$dir/run.sh" <<RUN
set -euo pipefail
source bench/claim.sh
claim "$dir/game.claim"
play_claimed "$dir/game.claim" sleep 30
RUN
bash "$dir/run.sh" & run=$!
for _ in $(seq 100); do
  game=$(cat "$dir/game.claim" 2>/dev/null || true)
  [ -n "$game" ] && [ "$game" != "$run" ] && break
  sleep 0.05
done
[ -n "$game" ] && [ "$game" != "$run" ] || fail "the claim never named the game's process"
kill "$run"; wait "$run" 2>/dev/null || true
kill -0 "$game" 2>/dev/null || fail "stopping the run stopped its game"
! claim "$dir/game.claim" || fail "a stopped run's game, still playing, was claimed again"
kill "$game"
for _ in $(seq 100); do kill -0 "$game" 2>/dev/null || break; sleep 0.05; done
claim "$dir/game.claim" || fail "the claim of a game that ended unwritten was not taken over"

# A game that succeeds removes its claim; one that fails keeps it and returns its status.
play_claimed "$dir/ok.claim" true
[ ! -e "$dir/ok.claim" ] || fail "a finished game left its claim"
status=0; play_claimed "$dir/bad.claim" false || status=$?
[ "$status" -eq 1 ] && [ -e "$dir/bad.claim" ] || fail "a failed game's status or claim was lost"
echo "claim test: ok"
