// Convex pair queries (≈44 vertices each), separated and colliding: KABouM's GJK vs
// libccd's GJK on the same support function vs FCL's convex path (libccd solver).
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/gjk.h"

namespace kaboum::geometry {
namespace {

struct Pair {
  ConvexPolytope a, b;
  Pose X_WA, X_WB;
};

ConvexPolytope RandomPolytope(std::mt19937& rng, int n, double size) {
  std::normal_distribution<double> normal;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i)
    points.push_back(size * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized());
  return ComputeConvexHull(points);
}

// 64 pairs whose bare shapes are separated (want_collide false) or overlapping.
const std::vector<Pair>& Pairs(bool want_collide) {
  static const auto make = [](bool collide) {
    std::mt19937 rng(collide ? 2 : 1);
    std::srand(collide ? 2 : 1);
    std::vector<Pair> pairs;
    while (pairs.size() < 64) {
      Pair p{RandomPolytope(rng, 44, 0.1), RandomPolytope(rng, 44, 0.1), Pose::Identity(), Pose::Identity()};
      p.X_WA.linear() = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
      p.X_WB.linear() = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
      std::uniform_real_distribution<double> u(-0.25, 0.25);
      p.X_WB.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
      const GjkResult r = GjkDistance(MakeShape(p.a, p.X_WA), MakeShape(p.b, p.X_WB));
      if (r.collide == collide && (collide || r.distance_upper > 1e-3)) pairs.push_back(p);
    }
    return pairs;
  };
  static const std::vector<Pair> separated = make(false), colliding = make(true);
  return want_collide ? colliding : separated;
}

void BM_KaboumGjk(benchmark::State& state) {
  const auto& pairs = Pairs(state.range(0) != 0);
  std::size_t i = 0;
  for (auto _ : state) {
    const Pair& p = pairs[i++ & 63];
    benchmark::DoNotOptimize(GjkCollide(MakeShape(p.a, p.X_WA), MakeShape(p.b, p.X_WB)).collide);
  }
}

void BM_LibccdGjk(benchmark::State& state) {
  const auto& pairs = Pairs(state.range(0) != 0);
  std::size_t i = 0;
  for (auto _ : state) {
    const Pair& p = pairs[i++ & 63];
    benchmark::DoNotOptimize(LibccdCollide(MakeShape(p.a, p.X_WA), MakeShape(p.b, p.X_WB)));
  }
}

void BM_FclConvexLibccd(benchmark::State& state) {
  const auto& pairs = Pairs(state.range(0) != 0);
  std::vector<std::pair<FclConvex, FclConvex>> fcl;
  for (const Pair& p : pairs) fcl.emplace_back(FclConvex(p.a), FclConvex(p.b));
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 63;
    benchmark::DoNotOptimize(FclConvexCollide(fcl[k].first, pairs[k].X_WA, fcl[k].second, pairs[k].X_WB));
  }
}

// Arg 0: separated pairs, 1: colliding pairs.
BENCHMARK(BM_KaboumGjk)->Arg(0)->Arg(1);
BENCHMARK(BM_LibccdGjk)->Arg(0)->Arg(1);
BENCHMARK(BM_FclConvexLibccd)->Arg(0)->Arg(1);

}  // namespace
}  // namespace kaboum::geometry

BENCHMARK_MAIN();
