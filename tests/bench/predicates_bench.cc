// Bounded predicates vs the exact baseline (FCL OBBRSS on the original meshes), same queries,
// same run: (a) one robot configuration vs a 30-body scene, broad phase included, on an arm
// of ≈ 22 convex pieces: the UR5 from ../shared/data decomposed at the default ε_d when
// present, else the committed ur_like_mesh arm (25 pieces); the broad phase is run both
// with our static AABB tree and with FCL's DynamicAABBTree behind the same narrow phase;
// (b) the swept volume of one motion of the UR-like arm (13 pieces, ≤ 50 convex sets) vs
// the scene. Scene: 30 ellipsoids, each an original mesh of 528 triangles enclosed by a
// 18-vertex convex polytope (≈ 540 bounded vertices in all).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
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
#include "../unit/geometry/robot_test_support.h"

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

// An arm of the static case, with the default link model through the test cache.
struct Arm {
  explicit Arm(const std::filesystem::path& urdf) : model(testing_internal::LoadTestRobot(urdf)) {}
  RobotModel model;
  BoundedRobot bounded{model};
  ExactRobot exact{model};
};

// One scene piece for the harness that runs the same narrow phase behind either tree.
struct ScenePiece {
  ConvexShape shape;
  Eigen::Vector3d center;
  double radius;
};

struct World {
  RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf");
  BoundedRobot robot{model};
  ExactRobot exact_robot{model};
  Arm mesh_arm{testing_internal::UrLikeMeshUrdf()};  // 25 pieces
  std::unique_ptr<Arm> ur5;                          // 48 pieces; when shared data is present
  std::vector<ScenePiece> scene_pieces;
  std::unique_ptr<AabbTree> own_tree;
  std::unique_ptr<FclAabbTree> fcl_tree;
  std::vector<TriangleMesh> originals;
  std::vector<ExactMesh> exact_meshes;
  std::vector<ExactObject> exact_objects;
  std::unique_ptr<BoundedScene> scene;
  std::size_t scene_vertices = 0;
  std::vector<Eigen::VectorXd> configurations;
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> motions;
  std::vector<SweptVolume> swept;

  World() {
    const auto ur5_urdf = testing::SharedData("robots/ur5/urdf/ur5_robot.local.urdf");
    if (!ur5_urdf.empty()) ur5 = std::make_unique<Arm>(ur5_urdf);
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
    std::vector<Aabb> boxes;
    for (const BoundedScene::Body& b : bodies) {
      for (std::size_t k = 0; k < b.body.pieces.size(); ++k) {
        scene_pieces.push_back({MakeShape(b.body.pieces[k], b.X_WO), b.X_WO * b.body.spheres[k].center,
                                b.body.spheres[k].radius});
        Aabb box;
        for (const Eigen::Vector3d& v : b.body.pieces[k].vertices) box.Extend({b.X_WO * v, b.X_WO * v});
        boxes.push_back(box);
      }
    }
    own_tree = std::make_unique<AabbTree>(boxes);
    fcl_tree = std::make_unique<FclAabbTree>(boxes);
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

// The production predicate: FK + RobotCollides (our static AABB tree inside BoundedScene).
void RobotVsSceneBounded(benchmark::State& state, const Arm& arm) {
  const World& w = TheWorld();
  std::vector<Pose> X;
  std::size_t i = 0, hits = 0, n = 0;
  for (auto _ : state) {
    ComputeLinkPoses(arm.model, Pose::Identity(), w.configurations[i++ % w.configurations.size()], &X);
    const bool hit = RobotCollides(arm.bounded, X, *w.scene);
    hits += hit;
    ++n;
    benchmark::DoNotOptimize(hit);
  }
  state.SetLabel(arm.model.name());
  state.counters["pieces"] = static_cast<double>(arm.bounded.num_pieces());
  state.counters["scene_vertices"] = static_cast<double>(w.scene_vertices);
  state.counters["collide_rate"] = static_cast<double>(hits) / std::max<std::size_t>(n, 1);
}

// RobotCollides' algorithm spelled out over a given tree (sphere box query, sphere test,
// GJK), so the two broad phases run the same narrow phase.
template <typename Tree>
bool ArmCollides(const World& w, const Arm& arm, Tree& tree, const std::vector<Pose>& X) {
  for (std::size_t l = 0; l < X.size(); ++l) {
    const BoundedBody& body = arm.bounded.link_body(static_cast<int>(l));
    for (std::size_t k = 0; k < body.pieces.size(); ++k) {
      const ConvexShape shape = MakeShape(body.pieces[k], X[l]);
      const Eigen::Vector3d c = X[l] * body.spheres[k].center;
      const double r = body.spheres[k].radius;
      const Aabb box{c.array() - r, c.array() + r};
      const bool hit = tree.Query(box, 0.0, [&](int j) {
        const ScenePiece& p = w.scene_pieces[j];
        if ((p.center - c).squaredNorm() > (r + p.radius) * (r + p.radius)) return false;
        return GjkCollide(shape, p.shape).collide;
      });
      if (hit) return true;
    }
  }
  return false;
}

template <typename Tree>
void RunArmWithTree(benchmark::State& state, const Arm& arm, Tree& tree) {
  const World& w = TheWorld();
  std::vector<Pose> X;
  std::size_t i = 0, hits = 0, n = 0;
  for (auto _ : state) {
    ComputeLinkPoses(arm.model, Pose::Identity(), w.configurations[i++ % w.configurations.size()], &X);
    const bool hit = ArmCollides(w, arm, tree, X);
    hits += hit;
    ++n;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["collide_rate"] = static_cast<double>(hits) / std::max<std::size_t>(n, 1);
}

void RobotVsSceneOwnTree(benchmark::State& state, const Arm& arm) {
  RunArmWithTree(state, arm, *TheWorld().own_tree);
}
void RobotVsSceneFclTree(benchmark::State& state, const Arm& arm) {
  RunArmWithTree(state, arm, *TheWorld().fcl_tree);
}

// Broad phase alone: every arm piece's sphere box against the scene's piece boxes.
template <typename Tree>
void RunBroadPhaseOnly(benchmark::State& state, const Arm& arm, Tree& tree) {
  const World& w = TheWorld();
  std::vector<std::vector<Aabb>> queries;
  std::vector<Pose> X;
  for (const Eigen::VectorXd& q : w.configurations) {
    ComputeLinkPoses(arm.model, Pose::Identity(), q, &X);
    std::vector<Aabb> boxes;
    for (std::size_t l = 0; l < X.size(); ++l) {
      const BoundedBody& body = arm.bounded.link_body(static_cast<int>(l));
      for (const BoundingSphere& s : body.spheres) boxes.push_back(SphereAabb(s, X[l]));
    }
    queries.push_back(std::move(boxes));
  }
  std::size_t i = 0, candidates = 0, n = 0;
  for (auto _ : state) {
    for (const Aabb& box : queries[i++ % queries.size()])
      tree.Query(box, 0.0, [&](int) {
        ++candidates;
        return false;
      });
    ++n;
  }
  state.counters["candidates"] = static_cast<double>(candidates) / std::max<std::size_t>(n, 1);
}

void BroadPhaseOwnTree(benchmark::State& state, const Arm& arm) {
  RunBroadPhaseOnly(state, arm, *TheWorld().own_tree);
}
void BroadPhaseFclTree(benchmark::State& state, const Arm& arm) {
  RunBroadPhaseOnly(state, arm, *TheWorld().fcl_tree);
}

void RobotVsSceneExact(benchmark::State& state, const Arm& arm) {
  const World& w = TheWorld();
  std::vector<Pose> X;
  std::size_t i = 0, hits = 0, n = 0;
  for (auto _ : state) {
    ComputeLinkPoses(arm.model, Pose::Identity(), w.configurations[i++ % w.configurations.size()], &X);
    const bool hit = ExactRobotCollides(arm.exact, X, w.exact_objects);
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

// The static cases once per arm: <case>/<arm> (ur_like_mesh always, ur5 with shared data).
void RegisterArmBenchmarks() {
  const World& w = TheWorld();
  std::vector<std::pair<std::string, const Arm*>> arms = {{"ur_like_mesh", &w.mesh_arm}};
  if (w.ur5) arms.emplace_back("ur5", w.ur5.get());
  using Case = void (*)(benchmark::State&, const Arm&);
  const std::vector<std::pair<std::string, Case>> cases = {
      {"BM_RobotVsScene_Bounded", &RobotVsSceneBounded}, {"BM_RobotVsScene_OwnTree", &RobotVsSceneOwnTree},
      {"BM_RobotVsScene_FclTree", &RobotVsSceneFclTree}, {"BM_RobotVsScene_Exact", &RobotVsSceneExact},
      {"BM_BroadPhase_OwnTree", &BroadPhaseOwnTree},     {"BM_BroadPhase_FclTree", &BroadPhaseFclTree}};
  for (const auto& [arm_name, arm] : arms)
    for (const auto& [case_name, run] : cases)
      benchmark::RegisterBenchmark((case_name + "/" + arm_name).c_str(),
                                   [run, arm](benchmark::State& state) { run(state, *arm); });
}

BENCHMARK(BM_SweptVsScene_Bounded);
BENCHMARK(BM_SweptVsScene_Exact);

}  // namespace
}  // namespace kaboum::geometry

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  kaboum::geometry::RegisterArmBenchmarks();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
