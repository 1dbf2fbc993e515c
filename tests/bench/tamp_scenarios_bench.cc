// The paper's scenario tables (§7, tables 1–3) reproduced end to end through the generic
// externs: every run loads a scenario folder (domain, problem, scene), plans with the
// knowledge-level planner and reports the paper's columns as counters (seconds unless
// named *_calls / counts). REMOVE n is generated for n = 2..20 in two layouts (random and
// in radial rows, where only the front object of a row can be picked); the baseline in
// the same run is the exact-geometry variant (dense FCL replay instead of bounding swept
// volumes) of the same scenario. BIMANUAL ASSEMBLY runs with breadth-first search (paper
// table 3), bounded and exact. KABOUM_BENCH_SMOKE=1 (ctest) runs only small instances.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "kaboum/tamp/scenario.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::tamp;

bool Smoke() { return std::getenv("KABOUM_BENCH_SMOKE") != nullptr; }

std::filesystem::path Dir(const std::string& name) {
  return kaboum::testing::SourceDir() / "scenarios" / name;
}

nlohmann::json ReadJson(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// REMOVE n instance: the committed scene with its objects replaced. Cans face the robot
// (their x axis points away from the base) so the side grasp approaches radially.
void RemoveInstance(int n, bool line, ScenarioOptions* options) {
  nlohmann::json scene = ReadJson(Dir("remove_n") / "scene.json");
  std::vector<Eigen::Vector2d> xy;
  if (line) {
    // Radial rows of up to 5 cans, 0.1 m apart: only the front can of a row is free.
    const int rows = (n + 4) / 5;
    for (int i = 0; i < n; ++i) {
      const int row = i % rows;
      const int k = i / rows;
      const double angle = rows == 1 ? 0.0 : -0.6 + 1.2 * row / (rows - 1);
      const double r = 0.5 + 0.1 * k;
      xy.emplace_back(r * std::cos(angle), r * std::sin(angle));
    }
  } else {
    std::mt19937 rng(42 + n);
    std::uniform_real_distribution<double> ux(0.48, 0.85), uy(-0.45, 0.45);
    while (static_cast<int>(xy.size()) < n) {
      const Eigen::Vector2d p(ux(rng), uy(rng));
      bool ok = true;
      for (const auto& q : xy) ok = ok && (p - q).norm() > 0.1;
      if (ok) xy.push_back(p);
    }
  }
  scene["objects"] = nlohmann::json::array();
  std::ostringstream objects, init;
  for (int i = 0; i < n; ++i) {
    const std::string name = "can" + std::to_string(i);
    scene["objects"].push_back({{"name", name},
                                {"type", "can"},
                                {"pose", {{"xyz", {xy[i].x(), xy[i].y(), 0.07}},
                                          {"rpy", {0, 0, std::atan2(xy[i].y(), xy[i].x())}}}}});
    objects << (i ? ", " : "") << name;
    init << (i ? ", " : "") << "add(Kf, !isRemoved(" << name << "))";
  }
  options->scene_text = scene.dump();
  options->problem_text = "problem removeGenerated for removeN\n  objects: " + objects.str() +
                          " : object\n  init: " + init.str() +
                          "\n  goal: forallK(?o : object) K(isRemoved(?o))\nend\n";
}

// STACKED n instance: n slots per stack (left, centre, right), b1..b(n-1) on the left, g
// in the centre; the goal stack g, b1, .., b(n-1) on the right.
void StackedInstance(int n, ScenarioOptions* options) {
  nlohmann::json scene = ReadJson(Dir("stacked_n") / "scene.json");
  // Tall stacks: a lower transit keeps the top slots reachable.
  if (n > 6) scene["sampling"]["lift_height"] = 0.1;
  const double x = scene["locations"][0]["pose"]["xyz"][0];
  const std::vector<std::pair<std::string, double>> stacks = {{"left", 0.45}, {"centre", 0.0}, {"right", -0.45}};
  scene["locations"] = nlohmann::json::array();
  std::ostringstream slots, init, goal, blocks;
  init << "add(Kf, handEmpty(mobile))";
  for (const auto& [name, y] : stacks) {
    for (int k = 1; k <= n; ++k) {
      std::ostringstream sn;
      sn << name << k;
      const std::string slot = sn.str();
      scene["locations"].push_back({{"name", slot}, {"pose", {{"xyz", {x, y, 0.3 + 0.025 + 0.05 * (k - 1)}}}}});
      slots << (slots.tellp() > 0 ? ", " : "") << slot;
      if (k == 1) {
        init << ", add(Kf, ground(" << slot << "))";
      } else {
        init << ", add(Kf, above(" << slot << ", " << name << (k - 1) << "))";
      }
      const bool occupied = (name == "left" && k < n) || (name == "centre" && k == 1);
      init << ", add(Kf, " << (occupied ? "!" : "") << "free(" << slot << "))";
    }
  }
  scene["objects"] = nlohmann::json::array();
  for (int k = 1; k < n; ++k) {
    std::ostringstream bn, ln;
    bn << 'b' << k;
    ln << "left" << k;
    const std::string b = bn.str();
    scene["objects"].push_back({{"name", b}, {"type", "block"}, {"location", ln.str()}});
    blocks << b << ", ";
    init << ", add(Kf, getObjectLocation(" << b << ") = left" << k << ")";
    goal << " & K(right" << (k + 1) << " = getObjectLocation(" << b << "))";
  }
  scene["objects"].push_back({{"name", "g"}, {"type", "block"}, {"location", "centre1"}});
  init << ", add(Kf, getObjectLocation(g) = centre1)";
  options->scene_text = scene.dump();
  std::ostringstream problem;
  problem << "problem stackedGenerated for stacked\n  objects: " << blocks.str()
          << "g : block\n  mobile : robot\n  " << slots.str() << " : slot\n  init: " << init.str()
          << "\n  goal: K(right1 = getObjectLocation(g))" << goal.str() << "\nend\n";
  options->problem_text = problem.str();
}

void Report(benchmark::State& state, const ScenarioReport& r) {
  if (!r.solved()) {
    state.SkipWithError(r.no_plan_reason.c_str());
    return;
  }
  if (!r.validation_error.empty() || (!r.replay.valid && r.replay.branches > 0)) {
    state.SkipWithError(("invalid plan: " + r.validation_error + r.replay.error).c_str());
    return;
  }
  const GeometryStats& g = r.geometry;
  state.counters["total_s"] = r.total_seconds;
  state.counters["preprocessing_s"] = r.preprocessing_seconds;
  state.counters["planning_s"] = r.planning_seconds;
  state.counters["symbolic_s"] = r.symbolic_seconds;
  state.counters["ik_calls"] = static_cast<double>(g.ik_calls);
  state.counters["ik_s"] = g.ik_seconds;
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
  Report(state, r);
}

void BM_StackedN(benchmark::State& state) {
  ScenarioOptions options;
  StackedInstance(static_cast<int>(state.range(0)), &options);
  options.search.algorithm = state.range(1) ? kaboum::planner::SearchAlgorithm::kBreadthFirst
                                            : kaboum::planner::SearchAlgorithm::kGreedyBestFirst;
  options.search.time_limit = 120;
  state.counters["n"] = static_cast<double>(state.range(0));
  RunOnce(state, "stacked_n", options);
}

void BM_RemoveN(benchmark::State& state) {
  ScenarioOptions options;
  RemoveInstance(static_cast<int>(state.range(0)), state.range(1) != 0, &options);
  options.world.exact_predicates = state.range(2) != 0;
  state.counters["n"] = static_cast<double>(state.range(0));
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
