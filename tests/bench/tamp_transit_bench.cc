// Sampling-based transit (kaboum/tamp/transit.h) in the cluttered test scene
// (tests/data/tamp/transit_wall.scene.json: a wall and two posts between a low reach on
// the arm's left and the mirror pose on its right; the direct joint interpolation hits the
// wall).
//
// BM_TransitCluttered/<planner>/<simplify>: one PlanTransit per iteration, a different
// seed each time (seeds 1, 2, …): planning time, joint-space path length (rad) and
// waypoints, edge checks per plan (bounded swept volumes), state checks and samples.
//
// BM_EdgeCheck/<kind>: the edge predicate alone on a fixed seeded set of random edges
// (length 0.3–3 rad, like the planner's range), as bounded swept-volume checks
// (TransitChecker::EdgeFree: certified, continuous) and as the baseline, discrete FCL
// checks on the original triangles at the same resolution (the sweep's own sub-step count
// per edge, TransitChecker::EdgeSubsteps, + 1 configurations). Both in the same run, on
// all edges (most hit the table: early exits) and on the free ones only (whole edge
// checked, like the edges the planner keeps). `misses` counts edges FCL finds colliding
// and the bound calls free (must be 0).
// KABOUM_BENCH_SMOKE=1 (ctest) runs fewer seeds and edges.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/tamp/transit.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

namespace g = kaboum::geometry;

bool Smoke() { return std::getenv("KABOUM_BENCH_SMOKE") != nullptr; }

Eigen::VectorXd Q(std::initializer_list<double> values) {
  Eigen::VectorXd q(static_cast<int>(values.size()));
  int i = 0;
  for (double v : values) q[i++] = v;
  return q;
}

const World& SceneWorld() {
  static const World world(
      LoadScene(testing::SourceDir() / "tests/data/tamp/transit_wall.scene.json"));
  return world;
}

TransitProblem Problem(const Eigen::VectorXd& start, const Eigen::VectorXd& goal) {
  return SceneWorld().model().MakeTransitProblem(0, start, goal);
}

void BM_TransitCluttered(benchmark::State& state) {
  const TransitProblem problem =
      Problem(Q({1.3, 0.6, 1.4, 0.5, 0, 0}), Q({-1.3, 0.6, 1.4, 0.5, 0, 0}));
  TransitOptions options;
  options.planner = state.range(0) == 0 ? TransitPlanner::kRrtConnect : TransitPlanner::kRrt;
  options.simplify = state.range(1) != 0;
  options.time_limit = 10;
  options.max_states = 50000;
  unsigned seed = 0;
  double length = 0, waypoints = 0, edges = 0, edge_hits = 0, states = 0, checks = 0, sweep_s = 0,
         gjk_s = 0, pieces = 0, simplify_s = 0;
  long failures = 0;
  for (auto _ : state) {
    options.seed = ++seed;
    const auto result = PlanTransit(problem, options);
    if (!result) {
      ++failures;
      continue;
    }
    const TransitStats& s = result->stats;
    length += JointPathLength(result->waypoints);
    waypoints += static_cast<double>(result->waypoints.size());
    edges += static_cast<double>(s.edge_checks);
    edge_hits += static_cast<double>(s.edge_collisions);
    states += static_cast<double>(s.states_sampled);
    checks += static_cast<double>(s.state_checks);
    pieces += static_cast<double>(s.swept_pieces);
    sweep_s += s.sweep_seconds;
    gjk_s += s.collision_seconds;
    simplify_s += s.simplify_seconds;
  }
  const double ok = std::max(1.0, static_cast<double>(seed) - static_cast<double>(failures));
  state.counters["path_length_rad"] = length / ok;
  state.counters["waypoints"] = waypoints / ok;
  state.counters["edge_checks"] = edges / ok;
  state.counters["edge_collisions"] = edge_hits / ok;
  state.counters["state_checks"] = checks / ok;
  state.counters["states_sampled"] = states / ok;
  state.counters["swept_pieces"] = pieces / ok;
  state.counters["sweep_ms"] = 1e3 * sweep_s / ok;
  state.counters["collision_ms"] = 1e3 * gjk_s / ok;
  state.counters["simplify_ms"] = 1e3 * simplify_s / ok;
  state.counters["failures"] = static_cast<double>(failures);
}

BENCHMARK(BM_TransitCluttered)
    ->ArgNames({"rrt", "simplify"})
    ->Args({0, 1})
    ->Args({0, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(Smoke() ? 2 : 40);

// Random edges of the planner's typical length, seeded, within the sampling box.
std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> Edges(int count) {
  const g::RobotModel& model = SceneWorld().robot(0);
  const Eigen::VectorXd lo = model.SamplingLower(), hi = model.SamplingUpper();
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> u01(0, 1), length(0.3, 3.0);
  std::normal_distribution<double> normal;
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> edges;
  while (static_cast<int>(edges.size()) < count) {
    Eigen::VectorXd a(model.num_dofs()), dir(model.num_dofs());
    for (int d = 0; d < a.size(); ++d) {
      a[d] = lo[d] + u01(rng) * (hi[d] - lo[d]);
      dir[d] = normal(rng);
    }
    const Eigen::VectorXd b = (a + dir.normalized() * length(rng)).cwiseMax(lo).cwiseMin(hi);
    edges.emplace_back(a, b);
  }
  return edges;
}

// Discrete FCL baseline: `steps` + 1 configurations along a → b, every moving link's
// triangles against every static's, stopping at the first contact.
bool DiscreteFclCollides(const g::ExactRobot& exact,
                         const std::vector<std::unique_ptr<g::ExactMesh>>& statics,
                         const Eigen::VectorXd& a, const Eigen::VectorXd& b, int steps) {
  const World& world = SceneWorld();
  const g::RobotModel& model = world.robot(0);
  std::vector<Pose> poses;
  for (int k = 0; k <= steps; ++k) {
    g::ComputeLinkPoses(model, world.model().robot_data(0).X_WB,
                        a + (b - a) * (static_cast<double>(k) / steps), &poses);
    for (std::size_t l = 0; l < poses.size(); ++l) {
      const g::ExactMesh* mesh = exact.link_mesh(static_cast<int>(l));
      if (!mesh || world.model().robot_data(0).rigid_with_root[l]) continue;
      for (std::size_t s = 0; s < statics.size(); ++s)
        if (g::ExactCollide(*mesh, poses[l], *statics[s], world.scene().statics[s].X_WS))
          return true;
    }
  }
  return false;
}

void BM_EdgeCheck(benchmark::State& state) {
  const bool bounded = state.range(0) == 0;
  const bool free_only = state.range(1) != 0;
  const World& world = SceneWorld();
  const g::ExactRobot exact(world.robot(0));
  std::vector<std::unique_ptr<g::ExactMesh>> statics;
  for (const auto& s : world.scene().statics)
    statics.push_back(std::make_unique<g::ExactMesh>(ShapeMesh(s.shape)));
  const auto all = Edges(Smoke() ? 20 : 400);
  TransitChecker checker(Problem(all[0].first, all[0].second));
  // free_only: the edges both predicates call free (no early exit: the whole edge is
  // checked, the planner's accepted edges).
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> edges;
  std::vector<int> steps;
  double configurations = 0;
  for (const auto& [a, b] : all) {
    const int n = checker.EdgeSubsteps(a, b);
    if (free_only && (!checker.EdgeFree(a, b) || DiscreteFclCollides(exact, statics, a, b, n)))
      continue;
    edges.emplace_back(a, b);
    steps.push_back(n);
    configurations += n + 1;
  }
  if (edges.empty()) {
    state.SkipWithError("no edges");
    return;
  }
  long collisions = 0, misses = 0;
  for (auto _ : state) {
    collisions = 0;
    for (std::size_t i = 0; i < edges.size(); ++i) {
      const bool hit =
          bounded ? !checker.EdgeFree(edges[i].first, edges[i].second)
                  : DiscreteFclCollides(exact, statics, edges[i].first, edges[i].second, steps[i]);
      collisions += hit;
    }
  }
  // One-sidedness on the same edges (outside the timed loop).
  for (std::size_t i = 0; i < edges.size(); ++i)
    if (DiscreteFclCollides(exact, statics, edges[i].first, edges[i].second, steps[i]) &&
        checker.EdgeFree(edges[i].first, edges[i].second))
      ++misses;
  state.counters["edges"] = static_cast<double>(edges.size());
  state.counters["colliding_edges"] = static_cast<double>(collisions);
  state.counters["substeps_per_edge"] = configurations / static_cast<double>(edges.size()) - 1;
  state.counters["misses"] = static_cast<double>(misses);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * edges.size()));
}

BENCHMARK(BM_EdgeCheck)
    ->ArgNames({"fcl", "free_only"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace kaboum::tamp

BENCHMARK_MAIN();
