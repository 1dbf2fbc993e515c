#!/usr/bin/env bash
# Proves .ci/check_deps.sh rejects what .ci/modules.txt forbids: in a tiny tree, the symbolic
# planner includes a geometry header, urdfdom and OMPL, and a link graph has the planner link
# geometry and OMPL, and a class has 21 public methods; a tree and a graph that keep to the
# table (a class of 20 public methods, its constructors, private methods and data aside) pass.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/planner/src" "$tmp/geometry/src"
printf '#include "kaboum/planner/knowledge.h"\n#include <vector>\n#include <unistd.h>\n#include <nlohmann/json.hpp>\n#include "model_internal.h"\n' > "$tmp/planner/src/ok.cc"
printf '// internal\n' > "$tmp/planner/src/model_internal.h"
printf '#include "kaboum/geometry/mesh.h"\n#include <fcl/fcl.h>\n' > "$tmp/geometry/src/ok.cc"
methods() {  # a class named $1 with $2 public methods (and what the count leaves out)
  printf 'class %s {\n public:\n  explicit %s(int n);\n  ~%s();\n  %s(const %s&) = delete;\n' "$1" "$1" "$1" "$1" "$1"
  for i in $(seq "$2"); do printf '  int M%d(int x) const { return x + n_; }\n' "$i"; done
  printf '  struct Options {\n    int a = 0;\n  };\n std::function<void(int)> callback;\n'
  printf ' private:\n  void Hidden();\n  int n_ = 0;\n};\n'
}
methods Fits 20 > "$tmp/planner/src/fits.h"
good_graph="$tmp/good.dot"
cat > "$good_graph" <<'DOT'
    "node1" -> "node2"  // kaboum_planner -> kaboum_common
    "node1" -> "node3" [ style = dotted ] // kaboum_planner -> nlohmann_json::nlohmann_json
    "node4" -> "node1"  // kaboum_tamp -> kaboum_planner
    "node4" -> "node5" [ style = dotted ] // kaboum_tamp -> ompl_all
DOT
bash "$here/check_deps.sh" "$tmp" --graph "$good_graph" >/dev/null ||
  { echo "check_deps.sh rejected a tree that keeps to the table"; exit 1; }

printf '#include "kaboum/geometry/mesh.h"\n#include <urdf_parser/urdf_parser.h>\n#include <ompl/base/SpaceInformation.h>\n' > "$tmp/planner/src/bad.cc"
methods TooBig 21 > "$tmp/planner/src/too_big.h"
bad_graph="$tmp/bad.dot"
cat "$good_graph" > "$bad_graph"
cat >> "$bad_graph" <<'DOT'
    "node1" -> "node6"  // kaboum_planner -> kaboum_geometry
    "node1" -> "node5" [ style = dotted ] // kaboum_planner -> ompl_all
DOT
if out="$(bash "$here/check_deps.sh" "$tmp" --graph "$bad_graph")"; then
  echo "check_deps.sh passed a tree with forbidden includes and links"; exit 1
fi
for expected in \
  "planner/src/bad.cc:1: module 'planner' must not include 'kaboum/geometry/mesh.h'" \
  "planner/src/bad.cc:2: module 'planner' must not include third-party 'urdf_parser/urdf_parser.h'" \
  "planner/src/bad.cc:3: module 'planner' must not include third-party 'ompl/base/SpaceInformation.h'" \
  "link graph: kaboum_planner -> kaboum_geometry: module 'planner' must not link 'geometry'" \
  "link graph: kaboum_planner -> ompl_all: module 'planner' must not link third-party 'ompl_all'" \
  "planner/src/too_big.h:1: class 'TooBig' has 21 public methods (at most 20)"; do
  grep -qF "$expected" <<<"$out" || { echo "missing: $expected"; echo "$out"; exit 1; }
done
[ "$(grep -c . <<<"$out")" -eq 6 ] || { echo "unexpected findings:"; echo "$out"; exit 1; }
echo "check_deps.sh rejects forbidden includes and link edges and a class of 21 public methods: ok"
