// Bounded predicates vs the exact baseline (FCL OBBRSS on the original meshes), same queries,
// same run: (a) one robot configuration vs a 30-body scene, broad phase included; (b) the
// swept volume of one motion vs the scene. Robot: the committed UR-like arm (13 convex
// pieces, 48 vertices each). Scene: 30 ellipsoids, each an original mesh of 528 triangles
// enclosed by a 18-vertex convex polytope (≈ 540 bounded vertices in all).
#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/predicates.h"
#include "kaboum/geometry/swept_volume.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

bool Smoke() { return std::getenv("KABOUM_BENCH_SMOKE") != nullptr; }

// UV ellipsoid (the "original" detailed mesh).
TriangleMesh Ellipsoid(const Eigen::Vector3d& r, int slices, int stacks) {
  TriangleMesh m;
  m.vertices.emplace_back(0, 0, r.z());
  for (int i = 1; i < stacks; ++i) {
    const double phi = M_PI * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double th = 2 * M_PI * j / slices;
      m.vertices.emplace_back(r.x() * std::sin(phi) * std::cos(th), r.y() * std::sin(phi) * std::sin(th),
                              r.z() * std::cos(phi));
    }
  }
  m.vertices.emplace_back(0, 0, -r.z());
  const auto ring = [&](int i, int j) { return static_cast<std::uint32_t>(1 + (i - 1) * slices + (j % slices)); };
  const auto bottom = static_cast<std::uint32_t>(m.vertices.size() - 1);
  for (int j = 0; j < slices; ++j) {
    m.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
    for (int i = 1; i + 1 < stacks; ++i) {
      m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
    m.triangles.push_back({bottom, ring(stacks - 1, j + 1), ring(stacks - 1, j)});
  }
  return m;
}

// A convex polytope enclosing the ellipsoid: a coarse unit-sphere polytope scaled so its
// facets clear the unit sphere, then stretched by the radii (affine maps keep enclosure).
ConvexPolytope EnclosingPolytope(const Eigen::Vector3d& r) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 3; ++i)
    for (int s : {-1, 1}) p.push_back(s * Eigen::Vector3d::Unit(i));
  for (int a : {-1, 1})
    for (int b : {-1, 1})
      for (int c : {-1, 1}) p.push_back(Eigen::Vector3d(a, b, c).normalized());
  for (int i = 0; i < 3; ++i) {  // 4 extra equatorial points for ~18 vertices
    if (i == 2) break;
    for (int s : {-1, 1}) p.push_back((s * Eigen::Vector3d::Unit(i) + Eigen::Vector3d::Unit((i + 1) % 3)).normalized());
  }
  ConvexPolytope unit = ComputeConvexHull(p);
  double inradius = 1;
  for (const Eigen::Vector4d& plane : unit.planes) inradius = std::min(inradius, -plane.w());
  std::vector<Eigen::Vector3d> scaled;
  for (const Eigen::Vector3d& v : unit.vertices) scaled.push_back((v / inradius).cwiseProduct(r));
  return ComputeConvexHull(scaled);
}

struct World {
  RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf");
  BoundedRobot robot{model};
  ExactRobot exact_robot{model};
  std::vector<TriangleMesh> originals;
  std::vector<ExactMesh> exact_meshes;
  std::vector<ExactObject> exact_objects;
  std::unique_ptr<BoundedScene> scene;
  std::size_t scene_vertices = 0;
  std::vector<Eigen::VectorXd> configurations;
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> motions;
  std::vector<SweptVolume> swept;

  World() {
    std::mt19937 rng(2024);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<BoundedScene::Body> bodies;
    // 30 objects on a 1.6 m x 1.6 m table at z = 0..0.5 around the robot (not on its base).
    while (bodies.size() < 30) {
      const Eigen::Vector3d c(1.6 * u(rng) - 0.8, 1.6 * u(rng) - 0.8, 0.5 * u(rng));
      if (c.head<2>().norm() < 0.25) continue;
      const Eigen::Vector3d r(0.02 + 0.06 * u(rng), 0.02 + 0.06 * u(rng), 0.03 + 0.08 * u(rng));
      originals.push_back(Ellipsoid(r, 24, 12));
      const ConvexPolytope poly = EnclosingPolytope(r);
      scene_vertices += poly.vertices.size();
      bodies.push_back({"object", MakeBoundedBody({poly}), MakePose(c)});
    }
    for (const TriangleMesh& m : originals) exact_meshes.emplace_back(m);
    for (std::size_t i = 0; i < bodies.size(); ++i) exact_objects.push_back({&exact_meshes[i], bodies[i].X_WO});
    scene = std::make_unique<BoundedScene>(std::move(bodies));
    const int n = Smoke() ? 8 : 256;
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd q(6);
      for (int d = 0; d < 6; ++d) q[d] = (2 * u(rng) - 1) * M_PI;
      configurations.push_back(q);
    }
    // Motions of ~0.4 rad per joint: ≤ 50 convex sets at ε = 0.05 m.
    for (int i = 0; i < (Smoke() ? 4 : 64); ++i) {
      Eigen::VectorXd a(6), b(6);
      for (int d = 0; d < 6; ++d) {
        a[d] = (2 * u(rng) - 1) * M_PI;
        b[d] = a[d] + 0.8 * u(rng) - 0.4;
      }
      motions.emplace_back(a, b);
      swept.push_back(ComputeSweptVolume(robot, Pose::Identity(), {a, b}, SweptVolumeOptions{.epsilon = 0.05}));
    }
  }
};

const World& TheWorld() {
  static const World world;
  return world;
}

void BM_RobotVsScene_Bounded(benchmark::State& state) {
  const World& w = TheWorld();
  std::vector<Pose> X;
  std::size_t i = 0, hits = 0, n = 0;
  for (auto _ : state) {
    ComputeLinkPoses(w.model, Pose::Identity(), w.configurations[i++ % w.configurations.size()], &X);
    const bool hit = RobotCollides(w.robot, X, *w.scene);
    hits += hit;
    ++n;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["pieces"] = static_cast<double>(w.robot.num_pieces());
  state.counters["scene_vertices"] = static_cast<double>(w.scene_vertices);
  state.counters["collide_rate"] = static_cast<double>(hits) / std::max<std::size_t>(n, 1);
}

void BM_RobotVsScene_Exact(benchmark::State& state) {
  const World& w = TheWorld();
  std::vector<Pose> X;
  std::size_t i = 0, hits = 0, n = 0;
  for (auto _ : state) {
    ComputeLinkPoses(w.model, Pose::Identity(), w.configurations[i++ % w.configurations.size()], &X);
    const bool hit = ExactRobotCollides(w.exact_robot, X, w.exact_objects);
    hits += hit;
    ++n;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["collide_rate"] = static_cast<double>(hits) / std::max<std::size_t>(n, 1);
}

void BM_SweptVsScene_Bounded(benchmark::State& state) {
  const World& w = TheWorld();
  std::size_t i = 0, hits = 0, n = 0, pieces = 0;
  for (const SweptVolume& s : w.swept) pieces = std::max(pieces, s.size());
  for (auto _ : state) {
    const bool hit = SweptCollides(w.swept[i++ % w.swept.size()], *w.scene);
    hits += hit;
    ++n;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["max_convex_sets"] = static_cast<double>(pieces);
  state.counters["collide_rate"] = static_cast<double>(hits) / std::max<std::size_t>(n, 1);
}

// Conventional: discrete FCL checks of the motion at steps fine enough that no point of the
// robot moves more than ε = 0.05 m between checks (Σ|Δq| · r_max / ε sub-steps).
void BM_SweptVsScene_Exact(benchmark::State& state) {
  const World& w = TheWorld();
  double reach = 0;
  for (std::size_t l = 0; l < w.model.num_links(); ++l) reach = std::max(reach, w.model.link_reach(static_cast<int>(l)));
  std::vector<Pose> X;
  std::size_t i = 0, hits = 0, n = 0, steps_total = 0;
  for (auto _ : state) {
    const auto& [a, b] = w.motions[i++ % w.motions.size()];
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().sum() * reach / 0.05)));
    bool hit = false;
    for (int k = 0; k <= steps && !hit; ++k) {
      ComputeLinkPoses(w.model, Pose::Identity(), a + (static_cast<double>(k) / steps) * (b - a), &X);
      hit = ExactRobotCollides(w.exact_robot, X, w.exact_objects);
    }
    steps_total += steps + 1;
    hits += hit;
    ++n;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["substeps"] = static_cast<double>(steps_total) / std::max<std::size_t>(n, 1);
  state.counters["collide_rate"] = static_cast<double>(hits) / std::max<std::size_t>(n, 1);
}

BENCHMARK(BM_RobotVsScene_Bounded);
BENCHMARK(BM_RobotVsScene_Exact);
BENCHMARK(BM_SweptVsScene_Bounded);
BENCHMARK(BM_SweptVsScene_Exact);

}  // namespace
}  // namespace kaboum::geometry

BENCHMARK_MAIN();
