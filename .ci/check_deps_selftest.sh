#!/usr/bin/env bash
# Proves .ci/check_deps.sh catches a forbidden include: builds a tiny tree where the
# symbolic planner includes a geometry header, and expects the check to fail on it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/planner/src" "$tmp/geometry/src"
printf '#include "kaboum/planner/knowledge.h"\n' > "$tmp/planner/src/ok.cc"
printf '#include "kaboum/geometry/mesh.h"\n' > "$tmp/planner/src/bad.cc"
printf '#include "kaboum/geometry/mesh.h"\n' > "$tmp/geometry/src/ok.cc"
if out="$(bash "$here/check_deps.sh" "$tmp")"; then
  echo "check_deps.sh passed a tree with a forbidden include"; exit 1
fi
grep -q "planner/src/bad.cc:1: module 'planner' must not include 'kaboum/geometry/mesh.h'" <<<"$out"
echo "check_deps.sh rejects the forbidden include: ok"
