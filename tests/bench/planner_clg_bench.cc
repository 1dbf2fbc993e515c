// The CLG contingent-benchmark suite: every instance under ../shared/data/contingent (a
// folder with d.pddl and p.pddl, and hidden*.pddl when present; skipped when the data is
// absent) and generated sizes of the regular families (tests/support clg_generators.h:
// bts-n, ebtcs-n, medpks-n, logistics, ctp chain-n, localize-n, unix-n, colorballs-n-k,
// doors-n, wumpus-n, egrid-n),
// planned with gbfs and the default
// heuristic, or with --heuristic=relaxed|worlds given to this binary; --time_limit=S sets
// the search's limit (wall seconds, default 60: raise it on a loaded machine). Counters: solved
// (0/1), cpu_s (process CPU seconds of one Plan()), actions (plan size), depth (worst-case
// actions on a branch), branches, expansions, validated (0/1: ValidatePlan in the hidden
// worlds, or in every world it enumerates). CLG's published times for comparison: bts30
// 1.2 s, bts50 6.9 s, bts70 26 s, logistics5 0.08 s, logistics7 0.10 s, logisticshuge
// 54 s, egrid5 3.2 s; CPOR's worst-case depths: colorballs-4-1 38, unix2 37.
// KABOUM_BENCH_SMOKE=1 (ctest) runs only small generated instances.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "kaboum/planner/planner.h"
#include "kaboum/testing/clg_generators.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::planner;
using kaboum::testing::ClgInstance;

HeuristicKind g_heuristic = HeuristicKind::kAuto;
double g_time_limit = 60.0;

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

void Run(benchmark::State& state, const std::function<Task()>& make) {
  Task task;
  try {
    task = make();
  } catch (const std::exception& e) {
    state.counters["solved"] = 0;
    state.SkipWithError((std::string("not read: ") + e.what()).c_str());
    return;
  }
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kGreedyBestFirst;
  options.heuristic = g_heuristic;
  options.time_limit = g_time_limit;
  options.max_memory_bytes = std::uint64_t{4} << 30;
  PlanResult r;
  double cpu = 0;
  for (auto _ : state) {
    const double t0 = CpuSeconds();
    r = Plan(task, externs, options);
    cpu = CpuSeconds() - t0;
    benchmark::DoNotOptimize(r.status);
  }
  state.counters["solved"] = r.status == PlanStatus::kSolved ? 1 : 0;
  state.counters["cpu_s"] = cpu;
  state.counters["expansions"] = static_cast<double>(r.statistics.expansions);
  if (r.status != PlanStatus::kSolved) {
    state.SkipWithError(
        (std::string(ToString(r.status)) + (r.limit.empty() ? "" : " (" + r.limit + ")")).c_str());
    return;
  }
  state.counters["actions"] = static_cast<double>(r.plan.num_actions());
  state.counters["depth"] = static_cast<double>(r.plan.depth());
  state.counters["branches"] = static_cast<double>(r.plan.num_leaves() - 1);
  const ValidationResult v = ValidatePlan(task, r.plan, externs);
  state.counters["validated"] = v.valid ? 1 : 0;
  if (!v.valid) state.SkipWithError(("invalid plan: " + v.error).c_str());
}

void Register(const std::string& name, const std::function<Task()>& make) {
  benchmark::RegisterBenchmark(("BM_Clg/" + name).c_str(), Run, make)
      ->Unit(benchmark::kMillisecond);
}

void RegisterGenerated(const ClgInstance& g) {
  Register(g.name, [g] {
    return ParseContingentPddl(g.domain, g.name + "/d.pddl", g.problem, g.name + "/p.pddl",
                               g.hidden, g.name + "/hidden.pddl");
  });
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc;) {
    if (std::strncmp(argv[i], "--heuristic=", 12) == 0)
      g_heuristic = ParseHeuristicKind(argv[i] + 12);
    else if (std::strncmp(argv[i], "--time_limit=", 13) == 0)
      g_time_limit = std::strtod(argv[i] + 13, nullptr);
    else {
      ++i;
      continue;
    }
    for (int j = i; j + 1 < argc; ++j) argv[j] = argv[j + 1];
    --argc;
  }
  benchmark::Initialize(&argc, argv);
  namespace kt = kaboum::testing;
  if (std::getenv("KABOUM_BENCH_SMOKE") != nullptr) {
    RegisterGenerated(kt::ClgBts(10));
    RegisterGenerated(kt::ClgLogistics(2, 2, 1));
    RegisterGenerated(kt::ClgCtpChain(3));
  } else {
    if (const auto root = kt::SharedData("contingent"); !root.empty()) {
      std::vector<std::filesystem::path> dirs;
      for (const auto& e : std::filesystem::recursive_directory_iterator(root))
        if (e.is_directory() && std::filesystem::exists(e.path() / "d.pddl") &&
            std::filesystem::exists(e.path() / "p.pddl"))
          dirs.push_back(e.path());
      std::sort(dirs.begin(), dirs.end());
      for (const auto& d : dirs)
        Register("shared/" + d.filename().string(), [d] {
          std::filesystem::path hidden;
          for (const auto& f : std::filesystem::directory_iterator(d))
            if (f.path().filename().string().rfind("hidden", 0) == 0) hidden = f.path();
          return ParseContingentPddl(ReadText(d / "d.pddl"), (d / "d.pddl").string(),
                                     ReadText(d / "p.pddl"), (d / "p.pddl").string(),
                                     hidden.empty() ? std::string() : ReadText(hidden),
                                     hidden.string());
        });
    }
    for (int n : {10, 30, 50, 70}) RegisterGenerated(kt::ClgBts(n));
    for (int n : {10, 30, 50, 70}) RegisterGenerated(kt::ClgEbtcs(n));
    for (int n : {10, 30, 60, 100, 199}) RegisterGenerated(kt::ClgMedpks(n));
    RegisterGenerated(kt::ClgLogistics(2, 2, 1));  // the size of logistics1
    RegisterGenerated(kt::ClgLogistics(5, 5, 5));  // logistics5: logistics-c5-s5-p5-a1
    RegisterGenerated(kt::ClgLogistics(7, 7, 7));
    RegisterGenerated(kt::ClgLogistics(10, 10, 10));
    for (int n : {1, 5, 10, 20}) RegisterGenerated(kt::ClgCtpChain(n));
    for (int n : {3, 5, 7, 9, 11}) RegisterGenerated(kt::ClgLocalize(n));
    // doors-n: n^((n-1)/2) worlds, each its own leaf of the plan tree (the open door of
    // every even column is sensed): doors9 already needs 6,561 leaves.
    for (int n : {5, 7}) RegisterGenerated(kt::ClgDoors(n));
    for (int n : {1, 2, 3, 4}) RegisterGenerated(kt::ClgUnix(n));  // unix2: CPOR's depth 37
    RegisterGenerated(kt::ClgColorballs(2, 2));
    RegisterGenerated(kt::ClgColorballs(3, 1));
    RegisterGenerated(kt::ClgColorballs(4, 1));  // CPOR's depth 38
    RegisterGenerated(kt::ClgColorballs(4, 2));
    // wumpus-n: the wumpus of each of the n - 2 diagonal pairs is smelt before stepping
    // next to it, one branch per pair and path; wumpus10 and beyond exceed the time limit.
    for (int n : {5, 6, 7, 8, 9}) RegisterGenerated(kt::ClgWumpus(n));
    for (int n : {2, 3, 4, 5}) RegisterGenerated(kt::ClgEgrid(n));
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
