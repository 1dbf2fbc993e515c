#!/usr/bin/env bash
# Timeless-prose check: the project's own code comments, headers, docs and scripts say what is
# and why, never which past work period, issue, commit or machine (history is git log).
# Usage: .ci/check_prose.sh [SOURCE_ROOT]    (exit 0 = clean, 1 = offending lines listed)
# Flags: numbered work periods, issue and acceptance numbers, the build machine named as
# such, and any word of 7-40 hex
# digits (a letter and a digit among them) that names a commit of this repository.
set -uo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
cd "$root" || exit 2

files=()
while IFS= read -r -d '' f; do files+=("$f"); done < <(
  git ls-files -z -- '*.cc' '*.h' '*.md' '*.sh' 'web/*.mjs' 'web/*.js' 'web/*.html' '*.cmake' 'CMakeLists.txt' '*/CMakeLists.txt' '.ci/*' 2>/dev/null)
[ ${#files[@]} -gt 0 ] || { echo "prose check: no files (not a git checkout?)"; exit 2; }

status=0
words='(\bsessions? ?[0-9]|\bsession-[0-9]|\bissue #?[0-9]+|\bacceptance (item )?[0-9]|\bthis (vm|machine)\b)'
# This script names the patterns it looks for; it is the one file allowed to.
out="$(grep -nHiE "$words" "${files[@]}" | grep -v '^\.ci/check_prose\.sh:')"
if [ -n "$out" ]; then echo "$out"; status=1; fi

# Hex words that are commits of this repository (exact: git resolves them, so a float
# literal such as 2e56789 passes unless it happens to name a commit).
while IFS=: read -r file line word; do
  if git cat-file -e "${word}^{commit}" 2>/dev/null; then
    echo "$file:$line: names commit $word"; status=1
  fi
done < <(grep -nHoiE '\b[0-9a-f]{7,40}\b' "${files[@]}" | grep -E ':[^:]*[a-f][^:]*$' | grep -E ':[^:]*[0-9][^:]*$' |
         grep -v '^\.ci/check_prose\.sh:')

if [ $status -eq 0 ]; then echo "timeless prose: ok"; fi
exit $status
