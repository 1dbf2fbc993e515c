#!/usr/bin/env bash
# Dependency-direction check (ARCHITECTURE.md): fails if a module includes a header of a
# module it must not depend on, or a third-party library outside its module's remit.
# Usage: .ci/check_deps.sh [SOURCE_ROOT]    (exit 0 = clean, 1 = violations listed)
set -uo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
cd "$root" || exit 2

# module folder : allowed kaboum/<module> includes : forbidden third-party include prefixes
rules=(
  "common:common:Eigen fcl ccd assimp urdf dds nlohmann spdlog"
  "geometry:common geometry:dds spdlog"
  "planner:common planner:Eigen fcl ccd assimp urdf dds"
  "planner/tamp:common planner geometry tamp:dds"
  "protocol:common protocol:Eigen fcl ccd assimp urdf"
  "drivers:common protocol geometry drivers:fcl ccd assimp urdf"
  "server:common protocol planner tamp geometry server:"
  "client:common protocol planner tamp geometry client:"
)

status=0
for rule in "${rules[@]}"; do
  IFS=: read -r dir allowed forbidden <<<"$rule"
  [ -d "$dir" ] || continue
  # planner/tamp is checked by its own rule, not as part of planner.
  prune=()
  [ "$dir" = planner ] && prune=(-path planner/tamp -prune -o)
  while IFS= read -r file; do
    while IFS= read -r hit; do
      line="${hit%%:*}"
      inc="$(sed -E 's/.*#[[:space:]]*include[[:space:]]*[<"]([^>"]+)[>"].*/\1/' <<<"${hit#*:}")"
      if [[ "$inc" == kaboum/* ]]; then
        mod="${inc#kaboum/}"; mod="${mod%%/*}"
        ok=0
        for a in $allowed; do [ "$mod" = "$a" ] && ok=1; done
        [ "$mod" = testing ] && ok=0
        if [ $ok -eq 0 ]; then
          echo "$file:$line: module '$dir' must not include '$inc' (allowed: $allowed)"
          status=1
        fi
      else
        for f in $forbidden; do
          if [[ "$inc" == "$f"/* || "$inc" == "$f" || "$inc" == "$f".h ]]; then
            echo "$file:$line: module '$dir' must not include third-party '$inc'"
            status=1
          fi
        done
      fi
    done < <(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]' "$file" || true)
  done < <(find "$dir" "${prune[@]}" -type f \( -name '*.h' -o -name '*.cc' -o -name '*.hpp' -o -name '*.cpp' \) -print)
done
if [ $status -eq 0 ]; then echo "dependency directions: ok"; fi
exit $status
