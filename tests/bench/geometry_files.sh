#!/usr/bin/env bash
# What a user's files get: for every mesh of the corpus, `kaboum geometry simplify` (.stl)
# and `kaboum geometry decompose` (.glb) at SHARE of the mesh's bounding-box diagonal, then
# `kaboum geometry check MESH FILE` on each written file. The corpus: Debian's
# assimp-testmodels (STL/OBJ/PLY, skipped when absent) and every mesh and robot link of
# ../shared/data (skipped when absent), or the files given after `--`. One line per file:
# the command's exit code, the check's exit code, the input vertices outside the file, the
# certified bound over ε. Exits 1 if a check fails.
#
#   tests/bench/geometry_files.sh [BUILD_DIR]   (default build/release)
#   SHARE=0.03 TIMEOUT=240 nice -n 10 tests/bench/geometry_files.sh build/release -- a.stl b.obj
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$root/build/release}"
shift || true
kaboum="$build/client/kaboum"
shared="${KABOUM_SHARED_DATA:-$root/../shared/data}"
models=/usr/share/assimp/models
SHARE="${SHARE:-0.01}" TIMEOUT="${TIMEOUT:-600}"
[[ -x "$kaboum" ]] || { echo "geometry_files.sh: $kaboum not built" >&2; exit 2; }
files=()
if [[ "${1:-}" == "--" ]]; then
  shift
  files=("$@")
else
  if [[ -d "$models" ]]; then
    mapfile -t -O "${#files[@]}" files < <(find "$models"/{STL,OBJ,PLY} -type f \
      \( -iname '*.stl' -o -iname '*.obj' -o -iname '*.ply' \) | sort)
  else
    echo "skip $models (not found: Debian package assimp-testmodels, deploy/setup.sh installs it)"
  fi
  if [[ -d "$shared" ]]; then
    mapfile -t -O "${#files[@]}" files < <(find "$shared"/meshes "$shared"/robots -type f \
      \( -iname '*.stl' -o -iname '*.obj' -o -iname '*.ply' -o -iname '*.dae' \) | sort)
  else
    echo "skip $shared (not found; set KABOUM_SHARED_DATA)"
  fi
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
status=0
for mesh in "${files[@]}"; do
  # The diagonal: the check's tolerance is 1e-9 of it.
  if ! "$kaboum" geometry check "$mesh" "$mesh" --json --samples 0 --max-check-vertices 1 \
      > "$work/self.json" 2> "$work/self.err"; then
    echo "$mesh rejected: $(tail -1 "$work/self.err")"
    continue
  fi
  eps=$(python3 -c "import json; print(json.load(open('$work/self.json'))['tolerance'] * 1e9 * $SHARE)")
  for run in "simplify stl" "decompose glb"; do
    read -r command ext <<< "$run"
    out="$work/out.$ext"
    rm -f "$out"
    code=0
    timeout "$TIMEOUT" "$kaboum" geometry "$command" "$mesh" -e "$eps" --no-cache --no-check \
      -o "$out" > "$work/run.txt" 2>&1 || code=$?
    ratio=$(sed -n 's/^certified \/ epsilon *//p' "$work/run.txt")
    if [[ ! -f "$out" ]]; then
      echo "$mesh $command: exit $code, no file: $(tail -1 "$work/run.txt")"
      (( code == 124 )) || status=1
      continue
    fi
    check=0
    "$kaboum" geometry check "$mesh" "$out" --samples 0 --json > "$work/check.json" || check=$?
    (( check == 0 )) || status=1
    outside=$(python3 -c "import json; c = json.load(open('$work/check.json')); print(c['vertices_outside'], 'of', c['vertices_tested'])")
    echo "$mesh $command .$ext: exit $code, check exit $check, outside $outside, certified/eps $ratio"
  done
done
exit $status
