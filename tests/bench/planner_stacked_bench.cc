// STACKED n OBJECTS (paper section 7.4), symbolic level only: one gripper, three
// locations, put a new block under a stack of n-1 keeping their order. Reports time,
// expansions, generated states and plan length for greedy best-first (the heuristic
// engine) for n = 2..50 and, as the baseline measured in the same run, breadth-first for
// n <= 6. The paper's PKS needed 64 s at n = 8 and timed out at n = 9.
// KABOUM_BENCH_SMOKE=1 (ctest) runs only small n.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "kaboum/planner/planner.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::planner;

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

Task StackedTask(int n) {
  const auto dir = kaboum::testing::SourceDir() / "data" / "domains";
  std::ostringstream p;
  p << "problem stacked" << n << " for stacked\n  objects: ";
  for (int i = 1; i < n; ++i) p << "b" << i << ", ";
  p << "g : block\n  left, centre, right : location\n  init: add(Kf, handEmpty), add(Kf, on(b1, left))";
  for (int i = 2; i < n; ++i) p << ", add(Kf, on(b" << i << ", b" << (i - 1) << "))";
  p << ", add(Kf, on(g, centre)), add(Kf, clear(b" << (n - 1) << ")), add(Kf, clear(g)), add(Kf, clear(right))\n";
  p << "  goal: K(on(b1, g))";
  for (int i = 2; i < n; ++i) p << " & K(on(b" << i << ", b" << (i - 1) << "))";
  p << "\nend\n";
  return ParseTask(ReadText(dir / "stacked.kab"), "stacked.kab", p.str(), "stacked_generated.kab");
}

void Run(benchmark::State& state, SearchAlgorithm algorithm) {
  const int n = static_cast<int>(state.range(0));
  const Task task = StackedTask(n);
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = algorithm;
  options.time_limit = 60.0;
  PlanResult r;
  for (auto _ : state) {
    r = Plan(task, externs, options);
    benchmark::DoNotOptimize(r.status);
  }
  if (r.status != PlanStatus::kSolved) {
    state.SkipWithError(std::string(ToString(r.status)).c_str());
    return;
  }
  const ValidationResult v = ValidatePlan(task, r.plan, externs);
  if (!v.valid) state.SkipWithError(("invalid plan: " + v.error).c_str());
  state.counters["n"] = n;
  state.counters["expansions"] = static_cast<double>(r.statistics.expansions);
  state.counters["generated"] = static_cast<double>(r.statistics.generated);
  state.counters["plan_length"] = static_cast<double>(r.plan.num_actions());
  state.counters["search_s"] = r.statistics.seconds;
}

void Sizes(benchmark::internal::Benchmark* b, int max_n) {
  const bool smoke = std::getenv("KABOUM_BENCH_SMOKE") != nullptr;
  for (int n = 2; n <= (smoke ? std::min(max_n, 5) : max_n); ++n) b->Arg(n);
  b->Unit(benchmark::kMillisecond);
}

void BM_StackedGreedyBestFirst(benchmark::State& state) { Run(state, SearchAlgorithm::kGreedyBestFirst); }
BENCHMARK(BM_StackedGreedyBestFirst)->Apply([](auto* b) { Sizes(b, 50); });

void BM_StackedBreadthFirst(benchmark::State& state) { Run(state, SearchAlgorithm::kBreadthFirst); }
BENCHMARK(BM_StackedBreadthFirst)->Apply([](auto* b) { Sizes(b, 6); });

}  // namespace

BENCHMARK_MAIN();
