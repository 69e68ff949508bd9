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
