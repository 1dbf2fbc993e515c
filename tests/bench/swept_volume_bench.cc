// Building a bounding swept volume (one UR-like motion) at ε = 50, 20, 10, 5 mm: time and
// convex-set count (grows like 1/sqrt(ε)).
#include <vector>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/swept_volume.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

void BM_ComputeSweptVolume(benchmark::State& state) {
  static const RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf");
  static const BoundedRobot robot(model);
  Eigen::VectorXd a(6), b(6);
  a << 0.0, -1.2, 1.0, -1.4, -1.57, 0.0;
  b << 1.2, -0.6, 0.4, -0.9, -1.0, 0.8;
  const double eps = state.range(0) / 1000.0;
  std::size_t pieces = 0;
  for (auto _ : state) {
    const SweptVolume sv = ComputeSweptVolume(robot, Pose::Identity(), {a, b}, SweptVolumeOptions{.epsilon = eps});
    pieces = sv.size();
    benchmark::DoNotOptimize(sv.pieces.data());
  }
  state.counters["convex_sets"] = static_cast<double>(pieces);
}

BENCHMARK(BM_ComputeSweptVolume)->Arg(50)->Arg(20)->Arg(10)->Arg(5);

}  // namespace
}  // namespace kaboum::geometry

BENCHMARK_MAIN();
