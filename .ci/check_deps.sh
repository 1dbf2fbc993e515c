#!/usr/bin/env bash
# Dependency check (ARCHITECTURE.md): every module uses only what .ci/modules.txt allows it —
# for its #includes (kaboum headers of other modules, third-party headers by prefix; the C++
# and POSIX standard headers and the module's own quoted headers are always allowed) and, given
# a CMake graph (`cmake --graphviz=FILE`), for every link edge of its targets.
# It also checks the size of classes: none of the modules' classes and structs has more than
# 20 public methods (.ci/public_methods.pl; .ci/class_size_pending.txt lists the older ones
# still to split).
# Usage: .ci/check_deps.sh [SOURCE_ROOT] [--graph DOT_FILE]    (exit 0 = clean, 1 = violations)
set -uo pipefail
root=""; graph=""
while [ $# -gt 0 ]; do
  case "$1" in
    --graph) graph="$2"; shift 2 ;;
    *) root="$1"; shift ;;
  esac
done
[ -n "$root" ] || root="$(cd "$(dirname "$0")/.." && pwd)"
checks="$(cd "$(dirname "$0")" && pwd)"
table="$checks/modules.txt"
[ -f "$root/.ci/modules.txt" ] && table="$root/.ci/modules.txt"
cd "$root" || exit 2

status=0
# POSIX / C headers a module may include (C++ standard headers have no '.' and no '/').
posix='^(unistd|fcntl|signal|spawn|malloc|poll|pthread|dirent|errno|stdio|stdlib|string|strings|time|dlfcn|ifaddrs|pwd|grp|termios|syslog|limits|stdint|sched|semaphore)\.h$|^(sys|netinet|arpa|net)/'

trim() { local s="$*"; s="${s#"${s%%[![:space:]]*}"}"; echo "${s%"${s##*[![:space:]]}"}"; }
while IFS='|' read -r mod mods incs links; do
  case "$mod" in \#*) continue ;; esac
  mod="$(trim "$mod")"; mods="$(trim "$mods")"; incs="$(trim "$incs")"
  [ -z "$mod" ] && continue
  [ -d "$mod" ] || continue
  allowed="$mod $mods"
  out="$(find "$mod" -type f \( -name '*.h' -o -name '*.cc' -o -name '*.hpp' -o -name '*.cpp' \) -print0 |
    xargs -0 -r grep -nHE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]' |
    awk -v mod="$mod" -v allowed="$allowed" -v incs="$incs" -v posix="$posix" '
      BEGIN { na = split(allowed, A, " "); ni = split(incs, I, " ") }
      {
        split($0, parts, ":"); file = parts[1]; line = parts[2]
        q = ($0 ~ /include[[:space:]]*"/)
        inc = $0; sub(/^[^#]*#[[:space:]]*include[[:space:]]*[<"]/, "", inc); sub(/[>"].*$/, "", inc)
        if (inc ~ /^kaboum\//) {
          m = inc; sub(/^kaboum\//, "", m); sub(/\/.*$/, "", m); ok = 0
          for (i = 1; i <= na; i++) if (m == A[i]) ok = 1
          if (!ok) printf "%s:%s: module '\''%s'\'' must not include '\''%s'\'' (it may use: %s)\n", file, line, mod, inc, allowed
          next
        }
        if (q) {  # a quoted non-kaboum header: the module'\''s own internal header
          dir = file; sub(/\/[^\/]*$/, "", dir)
          if ((getline tmp < (dir "/" inc)) >= 0) { close(dir "/" inc); next }
        } else if (inc !~ /[.\/]/ || inc ~ posix) next
        for (i = 1; i <= ni; i++) {
          p = I[i]
          if (inc == p || inc == p ".h" || inc == p ".hpp" || index(inc, p "/") == 1) next
        }
        printf "%s:%s: module '\''%s'\'' must not include third-party '\''%s'\'' (allowed prefixes: %s)\n", file, line, mod, inc, (ni ? incs : "none")
      }')"
  if [ -n "$out" ]; then echo "$out"; status=1; fi
done < "$table"

if [ -n "$graph" ]; then
  # Edges are written as comments: "a" -> "b" ... // a -> b
  out="$(grep -E '^[[:space:]]*"node[0-9]+" -> "node[0-9]+".*// ' "$graph" | sed 's|.*// ||' |
    awk -v table="$table" '
      BEGIN {
        while ((getline l < table) > 0) {
          if (l ~ /^[[:space:]]*#/ || l !~ /\|/) continue
          n = split(l, f, "|"); m = f[1]; gsub(/[[:space:]]/, "", m)
          mods[m] = m " " f[2]; links[m] = f[4]; known[m] = 1
        }
        exe["kaboum"] = "client"; exe["kaboumd"] = "server"; exe["kaboum-exec"] = "drivers"
      }
      function module_of(t,   m) {
        if (t in exe) return exe[t]
        if (t ~ /^kaboum_/) { m = t; sub(/^kaboum_/, "", m); if (m in known) return m }
        return ""
      }
      {
        from = $1; to = $3; fm = module_of(from)
        if (fm == "") next                      # edges of third-party or test targets
        if (to == "kaboum_options" || to == "Threads::Threads") next
        tm = module_of(to)
        if (tm != "") {
          split(mods[fm], M, " "); ok = 0
          for (i in M) if (M[i] == tm) ok = 1
          if (!ok) printf "link graph: %s -> %s: module '\''%s'\'' must not link '\''%s'\''\n", from, to, fm, tm
          next
        }
        split(links[fm], L, " "); ok = 0
        for (i in L) if (L[i] == to) ok = 1
        if (!ok) printf "link graph: %s -> %s: module '\''%s'\'' must not link third-party '\''%s'\''\n", from, to, fm, to
      }')"
  if [ -n "$out" ]; then echo "$out"; status=1; fi
fi
# Class size, over the same modules' sources.
sources=()
while IFS='|' read -r mod _; do
  case "$mod" in \#*) continue ;; esac
  mod="$(trim "$mod")"
  [ -n "$mod" ] && [ -d "$mod" ] || continue
  while IFS= read -r -d '' f; do sources+=("$f"); done < <(
    find "$mod" -type f \( -name '*.h' -o -name '*.cc' -o -name '*.hpp' -o -name '*.cpp' \) -print0 | sort -z)
done < "$table"
pending=()
[ -f .ci/class_size_pending.txt ] && pending=(--pending=.ci/class_size_pending.txt)
if [ ${#sources[@]} -gt 0 ]; then
  perl "$checks/public_methods.pl" --max=20 "${pending[@]}" "${sources[@]}" || status=1
fi
if [ $status -eq 0 ]; then echo "dependency directions: ok${graph:+ (includes and link graph)}, classes within 20 public methods"; fi
exit $status
