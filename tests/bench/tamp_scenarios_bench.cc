// The paper's scenario tables (§7, tables 1–3) reproduced end to end through the generic
// externs: every run loads a scenario folder (domain, problem, scene), plans with the
// knowledge-level planner and reports the paper's columns as counters (seconds unless
// named *_calls / counts). REMOVE n is generated for n = 2..20 in two layouts (random and
// in radial rows, where only the front object of a row can be picked), and with a shelf
// whose posts make the picks' transits sampling-based; the baseline in
// the same run is the exact-geometry variant (dense FCL replay instead of bounding swept
// volumes) of the same scenario. BIMANUAL ASSEMBLY runs with breadth-first search (paper
// table 3), bounded and exact; its stateful encoding (bimanual_assembly_geo, paper §6) with
// depth-first, breadth-first and iterative deepening search, bounded and exact.
// KABOUM_BENCH_SMOKE=1 (ctest) runs only small instances.

#include <benchmark/benchmark.h>

#include <cstdlib>

#include "kaboum/tamp/scenario.h"
#include "kaboum/testing/tamp_instances.h"

namespace {

using namespace kaboum::tamp;

bool Smoke() { return std::getenv("KABOUM_BENCH_SMOKE") != nullptr; }

std::filesystem::path Dir(const std::string& name) { return kaboum::testing::ScenarioDir(name); }

void Report(benchmark::State& state, const ScenarioReport& r) {
  if (!r.solved()) {
    state.SkipWithError(r.no_plan_reason.c_str());
    return;
  }
  if (!r.validated) {
    state.SkipWithError(("invalid plan: " + r.validation_error + " " + r.replay.error).c_str());
    return;
  }
  const GeometryStats& g = r.geometry;
  state.counters["total_s"] = r.total_seconds;
  state.counters["preprocessing_s"] = r.preprocessing_seconds;
  state.counters["planning_s"] = r.planning_seconds;
  state.counters["symbolic_s"] = r.symbolic_seconds;
  state.counters["ik_calls"] = static_cast<double>(g.ik_calls);
  state.counters["ik_s"] = g.ik_seconds;
  state.counters["pre_ik_calls"] = static_cast<double>(r.preprocessing_ik_calls);
  state.counters["pre_ik_s"] = r.preprocessing_ik_seconds;
  state.counters["path_calls"] = static_cast<double>(g.path_calls);
  state.counters["path_s"] = g.path_seconds;
  state.counters["sweep_s"] = g.sweep_seconds;
  state.counters["convex_bodies"] = static_cast<double>(g.convex_bodies);
  state.counters["collision_checks"] = static_cast<double>(g.collision_checks);
  state.counters["collision_s"] = g.collision_seconds;
  // Time in the geometric predicates (swept volumes + collision checks): what the paper's
  // bounded-vs-exact comparison (table 3 "Variant") measures; IK and paths are the same.
  state.counters["predicates_s"] = g.sweep_seconds + g.collision_seconds;
  state.counters["positive_pct"] =
      g.collision_checks ? 100.0 * g.positive_checks / g.collision_checks : 0.0;
  state.counters["transit_plans"] = static_cast<double>(g.transit_plans);
  state.counters["geometric_states"] = static_cast<double>(r.geometric_states);
  state.counters["actions"] = static_cast<double>(r.actions);
  state.counters["branches"] = static_cast<double>(r.branches);
  state.counters["waypoints"] = static_cast<double>(r.replay.waypoints);
}

void RunOnce(benchmark::State& state, const std::string& name, ScenarioOptions options) {
  ScenarioReport r;
  for (auto _ : state) {
    // Validation (exact replay of every branch) is not part of the paper's timings: it
    // runs once after the timed loop for the plan's waypoint count and validity.
    options.validate = false;
    try {
      r = RunScenario(Dir(name), options);
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      return;
    }
    benchmark::DoNotOptimize(r.result.status);
  }
  options.validate = true;
  const ScenarioReport checked = RunScenario(Dir(name), options);
  r.replay = checked.replay;
  r.validation_error = checked.validation_error;
  r.validated = checked.validated;
  Report(state, r);
}

void BM_StackedN(benchmark::State& state) {
  ScenarioOptions options;
  const kaboum::testing::TampInstance instance = kaboum::testing::StackedInstance(static_cast<int>(state.range(0)));
  options.scene_text = instance.scene_text;
  options.problem_text = instance.problem_text;
  options.search.algorithm = state.range(1) ? kaboum::planner::SearchAlgorithm::kBreadthFirst
                                            : kaboum::planner::SearchAlgorithm::kGreedyBestFirst;
  options.search.time_limit = 120;
  state.counters["n"] = static_cast<double>(state.range(0));
  RunOnce(state, "stacked_n", options);
}

void BM_RemoveN(benchmark::State& state) {
  ScenarioOptions options;
  const kaboum::testing::TampInstance instance =
      kaboum::testing::RemoveInstance(static_cast<int>(state.range(0)), state.range(1) != 0);
  options.scene_text = instance.scene_text;
  options.problem_text = instance.problem_text;
  options.world.exact_predicates = state.range(2) != 0;
  state.counters["n"] = static_cast<double>(state.range(0));
  RunOnce(state, "remove_n", options);
}

// REMOVE with a shelf (tamp_instances.h): two posts block the direct transits, so four of
// the five pick motions come from sampling transit (OMPL RRTConnect, bounded edges).
void BM_RemoveShelf(benchmark::State& state) {
  ScenarioOptions options;
  const kaboum::testing::TampInstance instance = kaboum::testing::RemoveShelfInstance(true);
  options.scene_text = instance.scene_text;
  options.problem_text = instance.problem_text;
  RunOnce(state, "remove_n", options);
}

void RemoveArgs(benchmark::internal::Benchmark* b) {
  const std::vector<int> ns = Smoke() ? std::vector<int>{2} : std::vector<int>{2, 3, 4, 5, 10, 15, 20};
  for (int line : {0, 1})
    for (int n : ns) b->Args({n, line, 0});
  // Baseline: exact predicates on the same instances.
  for (int n : Smoke() ? std::vector<int>{2} : std::vector<int>{5, 10, 20}) b->Args({n, 0, 1});
}

void BM_Scenario(benchmark::State& state, const std::string& name, bool exact,
                 kaboum::planner::SearchAlgorithm algorithm) {
  ScenarioOptions options;
  options.world.exact_predicates = exact;
  options.search.algorithm = algorithm;
  RunOnce(state, name, options);
}

}  // namespace

int main(int argc, char** argv) {
  using kaboum::planner::SearchAlgorithm;
  benchmark::Initialize(&argc, argv);
  benchmark::RegisterBenchmark("BM_RemoveN", BM_RemoveN)
      ->Apply(RemoveArgs)
      ->ArgNames({"n", "line", "exact"})
      ->Iterations(1)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_RemoveShelf", BM_RemoveShelf)->Iterations(1)->Unit(benchmark::kMillisecond);
  auto* stacked = benchmark::RegisterBenchmark("BM_StackedN", BM_StackedN);
  for (int n : Smoke() ? std::vector<int>{2} : std::vector<int>{2, 4, 6, 8}) stacked->Args({n, 0});
  if (!Smoke())
    for (int n : {2, 4, 6}) stacked->Args({n, 1});
  stacked->ArgNames({"n", "bfs"})->Iterations(1)->Unit(benchmark::kMillisecond);
  struct Case {
    const char* label;
    const char* dir;
    bool exact;
    SearchAlgorithm algorithm;
    bool in_smoke;
  };
  const Case cases[] = {
      {"force_sensing", "force_sensing", false, SearchAlgorithm::kGreedyBestFirst, true},
      {"force_sensing_exact", "force_sensing", true, SearchAlgorithm::kGreedyBestFirst, false},
      {"bartender", "bartender", false, SearchAlgorithm::kGreedyBestFirst, false},
      {"bartender_bfs", "bartender", false, SearchAlgorithm::kBreadthFirst, false},
      {"bartender_exact", "bartender", true, SearchAlgorithm::kGreedyBestFirst, false},
      {"bimanual_assembly_bfs", "bimanual_assembly", false, SearchAlgorithm::kBreadthFirst, true},
      {"bimanual_assembly_bfs_exact", "bimanual_assembly", true, SearchAlgorithm::kBreadthFirst, false},
      // The stateful encoding (paper §6, table 3's three search schemes, bounded vs exact).
      {"bimanual_geo_dfs", "bimanual_assembly_geo", false, SearchAlgorithm::kDepthFirst, false},
      {"bimanual_geo_bfs", "bimanual_assembly_geo", false, SearchAlgorithm::kBreadthFirst, true},
      {"bimanual_geo_ids", "bimanual_assembly_geo", false, SearchAlgorithm::kIterativeDeepening, false},
      {"bimanual_geo_dfs_exact", "bimanual_assembly_geo", true, SearchAlgorithm::kDepthFirst, false},
      {"bimanual_geo_bfs_exact", "bimanual_assembly_geo", true, SearchAlgorithm::kBreadthFirst, false},
      {"bimanual_geo_ids_exact", "bimanual_assembly_geo", true, SearchAlgorithm::kIterativeDeepening, false},
  };
  for (const Case& c : cases) {
    if (Smoke() && !c.in_smoke) continue;
    benchmark::RegisterBenchmark((std::string("BM_Scenario/") + c.label).c_str(), BM_Scenario,
                                 std::string(c.dir), c.exact, c.algorithm)
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
