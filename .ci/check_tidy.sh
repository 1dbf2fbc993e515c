#!/usr/bin/env bash
# clang-tidy (.clang-tidy) on the C++ sources that the last KABOUM_TIDY_COMMITS commits
# (default 20) changed, at most KABOUM_TIDY_MAX_FILES of them (default 30, the most recently
# changed first). A changed header is checked through the sources that include it.
# Needs the release build's compile_commands.json (build/release). Exit 1 on any finding.
set -euo pipefail
cd "$(dirname "$0")/.."
db=build/release
commits="${KABOUM_TIDY_COMMITS:-20}"
max="${KABOUM_TIDY_MAX_FILES:-30}"
[[ -f "$db/compile_commands.json" ]] || { echo "check_tidy: $db/compile_commands.json is missing (build the release preset first)" >&2; exit 2; }
command -v clang-tidy >/dev/null || { echo "check_tidy: clang-tidy is not installed (deploy/setup.sh installs it)" >&2; exit 2; }

available=$(git rev-list --count HEAD)
(( commits < available )) || commits=$((available - 1))
mapfile -t files < <(git log -n "$commits" --format= --name-only --diff-filter=AMR -- '*.cc' |
  awk 'NF && !seen[$0]++' | while read -r f; do
    [[ -f "$f" ]] && grep -qF "\"file\": \"$PWD/$f\"" "$db/compile_commands.json" && echo "$f"
  done | head -n "$max")
if (( ${#files[@]} == 0 )); then
  echo "check_tidy: no compiled C++ source changed in the last $commits commits"
  exit 0
fi
echo "check_tidy: ${#files[@]} sources changed in the last $commits commits"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
status=0
printf '%s\n' "${files[@]}" |
  xargs -P "${KABOUM_JOBS:-2}" -I{} sh -c 'clang-tidy -p "$1" --quiet --extra-arg=-Wno-unknown-warning-option "$2" 2>/dev/null || echo "FAILED $2"' _ "$db" {} >"$log" || status=1
if grep -q "^FAILED " "$log" || (( status != 0 )); then
  grep -E "(warning|error):|^FAILED " "$log" | sort -u
  echo "check_tidy: findings above (fix them, or NOLINT(check) with the reason)" >&2
  exit 1
fi
echo "check_tidy: ${#files[@]} sources clean"
