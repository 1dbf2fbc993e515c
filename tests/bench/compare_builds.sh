#!/usr/bin/env bash
# Old build against new build in one run: builds a given git revision (in a temporary
# worktree with its own build directory) and the current tree (build/release), then runs the
# benchmarks alternately — old, new, old, new … — so both builds see the same machine load,
# and prints per benchmark the median CPU time of the old and new runs and their ratio.
#
# Usage: tests/bench/compare_builds.sh OLD_REV [options]
#   --pairs N            old/new pairs of runs (default 3, at least 3)
#   --repetitions R      --benchmark_repetitions of each run (default 3)
#   --filter REGEX       --benchmark_filter (default all)
#   --min-time S         --benchmark_min_time of the benchmarks that choose their iterations
#   --benches "A B …"    benchmark executables without the kaboum_ prefix (default
#                        "tamp_scenarios_bench predicates_bench planner_stacked_bench")
#   --worktree DIR       where the old revision is checked out and built (default a new
#                        directory next to the repository, so ccache's base_dir matches;
#                        removed at the end unless --keep)
#   --keep               keep the old worktree and its build (a later run with --worktree
#                        DIR reuses them)
#   --out DIR            where the JSON of every run is written (default a temporary folder)
#   --no-build           run the benchmark executables the two build directories hold
#
# The medians are over every repetition of every run of one side (pairs × repetitions
# samples), CPU time, since other processes of the machine share it. Runs are niced
# (nice -n 10), builds nice -n 5 with -j2. Exit 0 when every run succeeded.
set -euo pipefail

usage() {
  sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

(( $# >= 1 )) || usage
old_rev=$1
shift
pairs=3
repetitions=3
filter=.
min_time=""
benches="tamp_scenarios_bench predicates_bench planner_stacked_bench"
worktree=""
keep=0
out=""
do_build=1
while (( $# > 0 )); do
  case $1 in
    --pairs) pairs=$2; shift 2 ;;
    --repetitions) repetitions=$2; shift 2 ;;
    --filter) filter=$2; shift 2 ;;
    --min-time) min_time=$2; shift 2 ;;
    --benches) benches=$2; shift 2 ;;
    --worktree) worktree=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    --out) out=$2; shift 2 ;;
    --no-build) do_build=0; shift ;;
    *) echo "compare_builds.sh: unknown option '$1'" >&2; usage ;;
  esac
done
if ! [[ $pairs =~ ^[0-9]+$ ]] || (( pairs < 3 )); then
  echo "compare_builds.sh: --pairs must be an integer >= 3, got '$pairs'" >&2
  exit 2
fi
if ! [[ $repetitions =~ ^[0-9]+$ ]] || (( repetitions < 1 )); then
  echo "compare_builds.sh: --repetitions must be a positive integer, got '$repetitions'" >&2
  exit 2
fi

repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
old_commit=$(git -C "$repo" rev-parse --verify "${old_rev}^{commit}")
read -r -a bench_list <<<"$benches"
targets=()
for b in "${bench_list[@]}"; do targets+=("kaboum_$b"); done

created_worktree=0
if [[ -z $worktree ]]; then
  worktree=$(mktemp -d "$(dirname "$repo")/kaboum-bench-old.XXXXXX")
  rmdir "$worktree"
fi
cleanup() {
  if (( created_worktree && !keep )); then
    git -C "$repo" worktree remove --force "$worktree" || true
  fi
}
trap cleanup EXIT
if [[ -d $worktree ]]; then
  have=$(git -C "$worktree" rev-parse HEAD)
  if [[ $have != "$old_commit" ]]; then
    echo "compare_builds.sh: $worktree is at $have, not $old_rev ($old_commit)" >&2
    exit 2
  fi
else
  git -C "$repo" worktree add --detach "$worktree" "$old_commit" >/dev/null
  created_worktree=1
fi
[[ -n $out ]] || out=$(mktemp -d "${TMPDIR:-/tmp}/kaboum-compare.XXXXXX")
mkdir -p "$out"

shared_data=$(realpath -m "$repo/../shared/data")
build() {  # build DIR: the release preset of the tree at DIR, the benchmark targets only
  (cd "$1" && cmake --preset release -DKABOUM_SHARED_DATA_DIR="$shared_data" >/dev/null &&
    nice -n 5 cmake --build --preset release -j2 --target "${targets[@]}")
}
if (( do_build )); then
  echo "=== building old ($old_rev = $(git -C "$repo" log --format='%h %s' -1 "$old_commit" | cut -c1-72)) in $worktree ==="
  build "$worktree"
  echo "=== building new ($repo, $(git -C "$repo" log --format='%h' -1)$(git -C "$repo" diff --quiet HEAD || echo ' + changes')) ==="
  build "$repo"
fi

# The runs use copies, so rebuilding either tree while they run does not change them.
declare -A binary=([old]="$out/bin.old" [new]="$out/bin.new")
mkdir -p "${binary[old]}" "${binary[new]}"
for t in "${targets[@]}"; do
  cp "$worktree/build/release/tests/$t" "${binary[old]}/"
  cp "$repo/build/release/tests/$t" "${binary[new]}/"
done
for (( i = 1; i <= pairs; ++i )); do
  for side in old new; do
    for b in "${bench_list[@]}"; do
      echo "=== pair $i/$pairs: $side kaboum_$b ==="
      nice -n 10 "${binary[$side]}/kaboum_$b" --benchmark_filter="$filter" \
        ${min_time:+--benchmark_min_time="$min_time"} \
        --benchmark_repetitions="$repetitions" --benchmark_report_aggregates_only=false \
        --benchmark_out="$out/$side.$b.$i.json" --benchmark_out_format=json >/dev/null
    done
  done
done

echo "=== median CPU time over $pairs runs x $repetitions repetitions (JSON in $out) ==="
python3 - "$out" <<'EOF'
import glob, json, os, statistics, sys

out = sys.argv[1]
times = {}  # (benchmark, side) -> CPU times in ms
order = []
for path in sorted(glob.glob(os.path.join(out, "*.json"))):
    side = os.path.basename(path).split(".")[0]
    with open(path) as f:
        data = json.load(f)
    for b in data["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration":
            continue
        scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b.get("time_unit", "ns")]
        name = b.get("run_name", b["name"])
        if name not in order:
            order.append(name)
        times.setdefault((name, side), []).append(b["cpu_time"] * scale)
width = max([len(n) for n in order] + [9])
print(f"{'benchmark':<{width}}  {'old ms':>12}  {'new ms':>12}  {'new/old':>8}")
for name in order:
    old, new = times.get((name, "old")), times.get((name, "new"))
    if not old or not new:
        print(f"{name:<{width}}  {'-' if not old else f'{statistics.median(old):12.3f}':>12}  "
              f"{'-' if not new else f'{statistics.median(new):12.3f}':>12}  {'(one side only)':>8}")
        continue
    mo, mn = statistics.median(old), statistics.median(new)
    ratio = mn / mo if mo > 0 else float("nan")
    print(f"{name:<{width}}  {mo:12.3f}  {mn:12.3f}  {ratio:8.3f}")
EOF
