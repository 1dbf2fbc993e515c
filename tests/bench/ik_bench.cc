// Closed-form UR IK (all solutions) vs numeric DLS IK on the same targets, same run.
#include <cstdlib>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/ik.h"
#include "kaboum/geometry/ik_ur.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

struct Setup {
  RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf",
                              UrdfLoadOptions{.tool_link = "tool0"});
  UrIkSolver solver{model, UrParameters::Ur5()};
  std::vector<Pose> targets;
  Setup() {
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-3.14159, 3.14159);
    for (int i = 0; i < (std::getenv("KABOUM_BENCH_SMOKE") ? 4 : 256); ++i) {
      Eigen::VectorXd q(6);
      for (int d = 0; d < 6; ++d) q[d] = u(rng);
      targets.push_back(ComputeToolPose(model, q));
    }
  }
};

const Setup& TheSetup() {
  static const Setup s;
  return s;
}

void BM_UrClosedFormIk(benchmark::State& state) {
  const Setup& s = TheSetup();
  std::size_t i = 0, solutions = 0, n = 0;
  for (auto _ : state) {
    const auto sol = s.solver.Solve(s.targets[i++ % s.targets.size()]);
    solutions += sol.size();
    ++n;
    benchmark::DoNotOptimize(sol.data());
  }
  state.counters["solutions_per_call"] = static_cast<double>(solutions) / std::max<std::size_t>(n, 1);
}

void BM_NumericIk(benchmark::State& state) {
  const Setup& s = TheSetup();
  std::size_t i = 0, ok = 0, n = 0;
  IkOptions options;
  for (auto _ : state) {
    const IkResult r = SolveIk(s.model, s.targets[i++ % s.targets.size()], Eigen::VectorXd::Zero(6), options);
    ok += r.success;
    ++n;
    benchmark::DoNotOptimize(r.q.data());
  }
  state.counters["success_rate"] = static_cast<double>(ok) / std::max<std::size_t>(n, 1);
}

BENCHMARK(BM_UrClosedFormIk);
BENCHMARK(BM_NumericIk);

}  // namespace
}  // namespace kaboum::geometry

BENCHMARK_MAIN();
