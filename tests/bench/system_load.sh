#!/usr/bin/env bash
# Load benchmark of one robot computer (docs/deploy.md, Many clients): kaboumd + kaboum-exec
# on a private loopback domain, then N concurrent `kaboum submit --watch --json` processes
# for N in CLIENTS, for each workload:
#   facts       planning only, fact-table REMOVE 5 (data/demo)
#   tamp        planning only, BARTENDER with real geometry on a cached scene (scenarios/)
#   facts-exec  the fact-table REMOVE 5 planned and executed (simulated robot, time scale 0)
#   tamp-exec   BARTENDER with real geometry planned and executed (simulated robot, time
#               scale 0; the daemon checks the goal on the world the executor reports)
# One table row per (workload, N): throughput (requests / wall time from the first launch
# to the last exit), client latency (process start -> verdict printed, what a script
# sees) p50/p90/p99, the daemon's request latency (accepted -> verdict, stats.total_s)
# p50/p90/p99, its queue wait p50/p99, the ideal queueing time (N x median plan time /
# workers: all N arriving at once), the daemon's CPU seconds during the row and its peak
# RSS (VmHWM), and how many requests succeeded / were refused queue_full / failed. After
# each 100-client row a line compares the p99 latencies with twice the ideal queueing time.
#
#   tests/bench/system_load.sh [BUILD_DIR=build/release] [CLIENTS="1 10 100 300"] [WORKLOADS="facts tamp facts-exec tamp-exec"]
#
# Not in CI (minutes on two cores); run it niced on a quiet machine. Needs only bash, awk
# and the built kaboumd, kaboum-exec and kaboum.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$root/build/release}" && pwd)
clients=${2:-"1 10 100 300"}
workloads=${3:-"facts tamp facts-exec tamp-exec"}
workers=2
work=$(mktemp -d /tmp/kaboum-load.XXXXXX)
export KABOUM_DDS_DOMAIN=$(( 100 + $$ % 100 ))
export KABOUM_DDS_TAG="load-$$"
export KABOUM_DDS_XML=
unset CYCLONEDDS_URI
daemon_pid= exec_pid=
stop() {
  [ -n "$exec_pid" ] && kill "$exec_pid" 2>/dev/null && wait "$exec_pid" 2>/dev/null || true
  [ -n "$daemon_pid" ] && kill "$daemon_pid" 2>/dev/null && wait "$daemon_pid" 2>/dev/null || true
  exec_pid= daemon_pid=
}
trap 'stop; rm -rf "$work"' EXIT

start() {  # hidden-world-or-empty
  "$build/server/kaboumd" --state-dir "$work/state-$RANDOM" --scene-root "$root/scenarios" \
    --workers "$workers" --queue-capacity 1000 --log-level warn > "$work/kaboumd.log" 2>&1 &
  daemon_pid=$!
  if [ -n "$1" ]; then
    "$build/drivers/kaboum-exec" --hidden-world "$1" --time-scale 0 \
      --state-dir "$work/exec-$RANDOM" > "$work/exec.log" 2>&1 &
    exec_pid=$!
  fi
  "$build/client/kaboum" list --timeout 60 > /dev/null
}
cpu_s() { awk '{printf "%.2f", ($14 + $15) / 100}' "/proc/$daemon_pid/stat"; }
hwm_mb() { awk '/VmHWM/ {printf "%.1f", $2 / 1024}' "/proc/$daemon_pid/status"; }
# p-th percentile (nearest rank) of the numbers on stdin
pct() { sort -g | awk -v p="$1" '{v[NR] = $1} END {if (!NR) {print "-"; exit} i = int(p * NR + 0.999); if (i < 1) i = 1; printf "%.3f", v[i]}'; }

printf '%-10s %5s %8s | %-23s | %-23s | %-15s | %8s | %7s %7s | %s\n' workload N 'req/s' \
  'client p50/p90/p99 s' 'daemon p50/p90/p99 s' 'queue p50/p99 s' 'ideal s' 'cpu s' 'rss MB' \
  'ok/queue_full/failed'
for w in $workloads; do
  case "$w" in
    facts) hidden= args=("$root/data/domains/remove_n.kab" "$root/data/demo/remove_5.kab"
                         "$root/data/demo/remove_5.scene.json" --no-execute) ;;
    tamp) hidden= args=("$root/scenarios/bartender/domain.kab" "$root/scenarios/bartender/problem.kab"
                        "$root/scenarios/bartender/scene.json" --tamp-dir bartender --no-execute) ;;
    facts-exec) hidden="$root/data/demo/remove_5.hidden.json"
                args=("$root/data/domains/remove_n.kab" "$root/data/demo/remove_5.kab"
                      "$root/data/demo/remove_5.scene.json") ;;
    tamp-exec) hidden="$root/data/demo/bartender_tamp.hidden.json"
               args=("$root/scenarios/bartender/domain.kab" "$root/scenarios/bartender/problem.kab"
                     "$root/scenarios/bartender/scene.json" --tamp-dir bartender) ;;
    *) echo "unknown workload $w" >&2; exit 2 ;;
  esac
  start "$hidden"
  # One request first: the TAMP scene is preprocessed and cached before the rows.
  "$build/client/kaboum" submit "${args[@]}" --watch --json --timeout 300 > "$work/warm.json"
  for n in $clients; do
    rm -rf "$work/run" && mkdir -p "$work/run"
    cpu0=$(cpu_s)
    t0=$(date +%s%N)
    pids=()
    for k in $(seq 1 "$n"); do
      ( s=$(date +%s%N)
        rc=0
        "$build/client/kaboum" submit "${args[@]}" --watch --json --timeout 600 \
          > "$work/run/$k.json" 2> "$work/run/$k.err" || rc=$?
        e=$(date +%s%N)
        echo "$rc $(( (e - s) / 1000000 ))" > "$work/run/$k.t" ) &
      pids+=($!)
    done
    wait "${pids[@]}"
    t1=$(date +%s%N)
    cpu1=$(cpu_s)
    wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.3f", (b - a) / 1e9}')
    cat "$work"/run/*.t | awk '{print $2 / 1000}' > "$work/client.txt"
    : > "$work/total.txt"; : > "$work/queue.txt"; : > "$work/plan.txt"
    ok=0 full=0 failed=0
    for k in $(seq 1 "$n"); do
      f="$work/run/$k.json"
      state=$(grep -m1 -o '"state": "[a-z_]*"' "$f" | head -1 | cut -d'"' -f4 || true)
      reason=$(grep -m1 -o '"reason": "[a-z_]*"' "$f" | head -1 | cut -d'"' -f4 || true)
      if [ "$state" = succeeded ]; then ok=$((ok + 1))
      elif [ "$reason" = queue_full ]; then full=$((full + 1))
      else failed=$((failed + 1)); fi
      for key in total_s queue_wait_s plan_s; do
        v=$(grep -m1 -o "\"$key\": [0-9.e+-]*" "$f" | awk '{print $2}' || true)
        [ -n "$v" ] && echo "$v" >> "$work/${key%%_*}.txt"
      done
    done
    plan_med=$(pct 0.5 < "$work/plan.txt")
    ideal=$(awk -v n="$n" -v p="$plan_med" -v w="$workers" 'BEGIN {printf "%.3f", n * p / w}')
    printf '%-10s %5d %8.1f | %7s %7s %7s | %7s %7s %7s | %7s %7s | %8s | %7.2f %7s | %d/%d/%d\n' \
      "$w" "$n" "$(awk -v n="$n" -v t="$wall" 'BEGIN {print n / t}')" \
      "$(pct 0.5 < "$work/client.txt")" "$(pct 0.9 < "$work/client.txt")" "$(pct 0.99 < "$work/client.txt")" \
      "$(pct 0.5 < "$work/total.txt")" "$(pct 0.9 < "$work/total.txt")" "$(pct 0.99 < "$work/total.txt")" \
      "$(pct 0.5 < "$work/queue.txt")" "$(pct 0.99 < "$work/queue.txt")" "$ideal" \
      "$(awk -v a="$cpu0" -v b="$cpu1" 'BEGIN {print b - a}')" "$(hwm_mb)" "$ok" "$full" "$failed"
    if [ "$n" -eq 100 ]; then
      awk -v w="$w" -v c="$(pct 0.99 < "$work/client.txt")" -v d="$(pct 0.99 < "$work/total.txt")" \
          -v i="$ideal" 'BEGIN {
        printf "  %s, 100 clients: p99 client %.3f s, daemon %.3f s; 2 x ideal %.3f s: client %s, daemon %s\n",
          w, c, d, 2 * i, (c <= 2 * i ? "within" : "over"), (d <= 2 * i ? "within" : "over") }'
    fi
    if [ "$failed" -gt 0 ]; then
      echo "  failed clients' errors:" >&2
      cat "$work"/run/*.err | sort | uniq -c | head -5 >&2
    fi
  done
  stop
done
