# Sourced by the per-game table scripts, so runs on several cores can share a row's folder.
# claim FILE: claims a game for this run: true unless a live process holds FILE (a killed
# run's claim is taken over). The caller removes FILE once the game's result is written.
claim() {
  local file=$1 holder
  if ! (set -o noclobber; echo $$ > "$file") 2>/dev/null; then
    holder=$(cat "$file" 2>/dev/null || true)
    if [ -n "$holder" ] && [ "$holder" != $$ ] && kill -0 "$holder" 2>/dev/null; then
      return 1
    fi
    echo $$ > "$file"
  fi
}

# play_claimed FILE CMD...: plays a game claimed by `claim FILE`, with FILE naming the game's
# own process while it runs, so stopping the script that started it (pkill, TERM) leaves the
# game to finish under its claim instead of freeing it for another run to replay. Ctrl-C
# (INT) stops the game too. Returns CMD's status; FILE is removed once CMD succeeds.
play_claimed() {
  local file=$1 game status=0
  shift
  "$@" &
  game=$!
  echo "$game" > "$file"
  trap 'kill "$game" 2>/dev/null' INT
  wait "$game" || status=$?
  trap - INT
  [ "$status" -eq 0 ] && rm -f "$file"
  return "$status"
}
