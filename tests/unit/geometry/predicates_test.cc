#include "kaboum/geometry/predicates.h"

#include <cstdlib>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"
#include "robot_test_support.h"

namespace kaboum::geometry {
namespace {

using testing_internal::LoadTestRobot;
using testing_internal::UrLikeMeshUrdf;

// The predicate precision ε of the property tests; links are loaded with
// ε_d = LinkModelEpsilon(ε) = kDefaultLinkEpsilon (the loader's default).
constexpr double kEpsilon = 0.02;

// Samples per robot: small by default so CI stays fast; KABOUM_PROPERTY_SAMPLES=100000 for
// the acceptance run.
int PropertySamples(int fallback) {
  if (const char* env = std::getenv("KABOUM_PROPERTY_SAMPLES")) return std::max(1, std::atoi(env));
  return fallback;
}

TriangleMesh BoxMesh(const Eigen::Vector3d& size) {
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i)
    corners.emplace_back((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                         (i & 4 ? 0.5 : -0.5) * size.z());
  return ConvexToMesh(ComputeConvexHull(corners));
}

// A random convex object: a box or a hull of points on an ellipsoid, 2–30 cm.
TriangleMesh RandomObject(std::mt19937& rng) {
  std::uniform_real_distribution<double> size(0.02, 0.3);
  if (rng() % 2 == 0) return BoxMesh({size(rng), size(rng), size(rng)});
  std::normal_distribution<double> n;
  const Eigen::Vector3d radii(size(rng) / 2, size(rng) / 2, size(rng) / 2);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 30; ++i)
    points.push_back(Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized().cwiseProduct(radii));
  return ConvexToMesh(ComputeConvexHull(points));
}

Pose RandomPose(std::mt19937& rng, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::uniform_real_distribution<double> u(0, 1);
  Pose X = Pose::Identity();
  std::normal_distribution<double> n;
  X.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  X.translation() = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  return X;
}

Eigen::VectorXd RandomQ(const RobotModel& m, std::mt19937& rng) {
  return testing_internal::RandomConfiguration(m, rng);
}

// Point-in-closed-mesh by ray parity (Möller–Trumbore), for the containment part of the oracle.
bool InsideMesh(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.5773, 0.5774, 0.5775).normalized();
  int crossings = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d e1 = mesh.vertices[t[1]] - a, e2 = mesh.vertices[t[2]] - a;
    const Eigen::Vector3d h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d qv = s.cross(e1);
    const double v = dir.dot(qv) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(qv) / det > 0) ++crossings;
  }
  return crossings % 2 == 1;
}

struct Stats {
  int samples = 0, exact_collisions = 0, false_free = 0, false_collisions = 0;
  double max_false_collision_distance = 0;
};

// Exact oracle for one link mesh vs one object mesh: crossing surfaces or nesting.
bool ExactLinkHit(const ExactMesh& link, const TriangleMesh& link_mesh, const Pose& X_WL,
                  const ExactMesh& object, const TriangleMesh& object_mesh, const Pose& X_WO) {
  if (ExactCollide(link, X_WL, object, X_WO)) return true;
  if (InsideMesh(object_mesh, X_WO.inverse() * (X_WL * link_mesh.vertices[0]))) return true;
  return InsideMesh(link_mesh, X_WL.inverse() * (X_WO * object_mesh.vertices[0]));
}

// Runs the one-sided property for `model`: zero false "free" (checked by the caller); with
// `check_precision`, every false "collision" has exact distance <= the links' convex model
// error (+ round-off), which the ε budget keeps <= ε.
Stats RunRobotVsObjects(const RobotModel& model, int samples, std::uint32_t seed,
                        const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                        bool check_precision = true) {
  const BoundedRobot robot(model);
  const ExactRobot exact(model);
  std::mt19937 rng(seed);
  std::vector<Pose> X_WL;
  Stats stats;
  const double model_error = model.convex_error();
  if (check_precision) {
    EXPECT_LE(model_error, LinkModelEpsilon(kEpsilon)) << model.name();
  }
  for (int i = 0; i < samples; ++i) {
    ComputeLinkPoses(model, Pose::Identity(), RandomQ(model, rng), &X_WL);
    const TriangleMesh object_mesh = RandomObject(rng);
    // Half the objects anywhere in the workspace box, half near a random link (many
    // near-contact cases).
    Pose X_WO = RandomPose(rng, lo, hi);
    if (rng() % 2 == 0) {
      const Eigen::Vector3d c = X_WL[rng() % X_WL.size()].translation();
      X_WO = RandomPose(rng, c - Eigen::Vector3d::Constant(0.25), c + Eigen::Vector3d::Constant(0.25));
    }
    const ExactMesh object(object_mesh);
    const BoundedScene scene({{"object", MakeBoundedBody({ComputeConvexHull(object_mesh.vertices)}), X_WO}});
    const bool bounded = RobotCollides(robot, X_WL, scene);
    bool truth = false;
    for (int l = 0; l < static_cast<int>(model.num_links()) && !truth; ++l) {
      if (!exact.link_mesh(l)) continue;
      truth = ExactLinkHit(*exact.link_mesh(l), model.links()[l].mesh, X_WL[l], object, object_mesh, X_WO);
    }
    ++stats.samples;
    stats.exact_collisions += truth;
    if (truth && !bounded) ++stats.false_free;
    if (!truth && bounded) {
      ++stats.false_collisions;
      const double d = ExactRobotDistance(exact, X_WL, {{&object, X_WO}});
      stats.max_false_collision_distance = std::max(stats.max_false_collision_distance, d);
      if (check_precision) {
        EXPECT_LE(d, model_error + 1e-9) << "sample " << i;
        EXPECT_LE(d, kEpsilon) << "sample " << i;
      }
    }
  }
  return stats;
}

void Report(const std::string& name, const Stats& s) {
  ::testing::Test::RecordProperty(name + "_samples", s.samples);
  ::testing::Test::RecordProperty(name + "_exact_collisions", s.exact_collisions);
  ::testing::Test::RecordProperty(name + "_false_collisions", s.false_collisions);
  ::testing::Test::RecordProperty(name + "_max_false_collision_distance_um",
                                  static_cast<int>(1e6 * s.max_false_collision_distance));
  if (std::getenv("KABOUM_PROPERTY_REPORT")) {
    std::printf("%s: samples %d exact collisions %d false free %d false collisions %d max exact distance of false collisions %.6f m\n",
                name.c_str(), s.samples, s.exact_collisions, s.false_free, s.false_collisions,
                s.max_false_collision_distance);
  }
}

// Generated UR-like robot (primitives, near-exact hulls): never a false free; every false
// alarm within the model error (< 1 mm).
TEST(PredicatesTest, UrLikeRobotVsRandomObjectsIsOneSided) {
  const RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf");
  const Stats s = RunRobotVsObjects(model, PropertySamples(3000), 42, {-0.9, -0.9, -0.3}, {0.9, 0.9, 1.0});
  Report("ur_like", s);
  EXPECT_EQ(s.false_free, 0);
  EXPECT_GT(s.exact_collisions, s.samples / 10);
}

// Generated UR-like robot with non-convex link meshes, decomposed at the default
// ε_d = ε/2 (fresh-clone stand-in for the UR5): never a false free, every false alarm has
// exact distance <= ε_d <= ε.
TEST(PredicatesTest, UrLikeMeshDecomposedIsEpsilonPrecise) {
  const RobotModel model = LoadTestRobot(UrLikeMeshUrdf());
  const Stats s = RunRobotVsObjects(model, PropertySamples(2000), 45, {-0.9, -0.9, -0.3}, {0.9, 0.9, 1.0});
  Report("ur_like_mesh", s);
  EXPECT_EQ(s.false_free, 0);
  EXPECT_GT(s.exact_collisions, s.samples / 10);
}

// The same robot with one hull per link (decomposition_epsilon = 0) has false alarms far
// beyond ε: the property above is sensitive to the link model.
TEST(PredicatesTest, UrLikeMeshOneHullPerLinkIsNotEpsilonPrecise) {
  const RobotModel model = LoadTestRobot(UrLikeMeshUrdf(), "", 0.0);
  const Stats s = RunRobotVsObjects(model, PropertySamples(1000), 46, {-0.9, -0.9, -0.3}, {0.9, 0.9, 1.0},
                                    /*check_precision=*/false);
  Report("ur_like_mesh_hulls", s);
  EXPECT_EQ(s.false_free, 0);
  EXPECT_GT(s.max_false_collision_distance, kEpsilon);
}

// UR5 from ../shared/data, default link model (decomposition at ε/2, cached): never a
// false free, every false alarm within ε.
TEST(PredicatesTest, Ur5VsRandomObjectsIsEpsilonPrecise) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  const RobotModel model = LoadTestRobot(testing::SharedData("robots/ur5/urdf/ur5_robot.local.urdf"));
  const Stats s = RunRobotVsObjects(model, PropertySamples(2000), 43, {-0.9, -0.9, -0.3}, {0.9, 0.9, 1.0});
  Report("ur5", s);
  EXPECT_EQ(s.false_free, 0);
  EXPECT_GT(s.exact_collisions, s.samples / 10);
}

// Panda from ../shared/data, default link model: never a false free, false alarms within ε.
TEST(PredicatesTest, PandaVsRandomObjectsIsEpsilonPrecise) {
  KABOUM_REQUIRE_SHARED_DATA("robots/panda");
  const RobotModel model = LoadTestRobot(testing::SharedData("robots/panda/urdf/panda.local.urdf"));
  const Stats s = RunRobotVsObjects(model, PropertySamples(2000), 44, {-0.8, -0.8, -0.2}, {0.8, 0.8, 1.2});
  Report("panda", s);
  EXPECT_EQ(s.false_free, 0);
  EXPECT_GT(s.exact_collisions, s.samples / 10);
}

// Self-collision never misses a collision between non-adjacent links (exact FCL oracle).
TEST(PredicatesTest, SelfCollisionIsOneSided) {
  const RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf");
  const BoundedRobot robot(model);
  const ExactRobot exact(model);
  std::mt19937 rng(3);
  std::vector<Pose> X;
  int exact_hits = 0;
  for (int i = 0; i < PropertySamples(3000); ++i) {
    ComputeLinkPoses(model, Pose::Identity(), RandomQ(model, rng), &X);
    bool truth = false;
    for (const auto& [a, b] : model.self_check_pairs())
      truth = truth || ExactCollide(*exact.link_mesh(a), X[a], *exact.link_mesh(b), X[b]);
    exact_hits += truth;
    if (truth) {
      EXPECT_TRUE(RobotSelfCollides(robot, X)) << i;
    }
  }
  EXPECT_GT(exact_hits, 0);
  // The zero configuration (arm stretched out) is free.
  ComputeLinkPoses(model, Pose::Identity(), Eigen::VectorXd::Zero(6), &X);
  EXPECT_FALSE(RobotSelfCollides(robot, X));
}

// A held object moves with its link and is checked against the scene.
TEST(PredicatesTest, HeldObjectSweepsWithItsLink) {
  const RobotModel model = LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf",
                                    UrdfLoadOptions{.tool_link = "tool0"});
  const BoundedRobot robot(model);
  std::vector<Pose> X;
  ComputeLinkPoses(model, Pose::Identity(), Eigen::VectorXd::Zero(6), &X);
  const BoundedBody cup = MakeBoundedBody({ComputeConvexHull(BoxMesh({0.05, 0.05, 0.1}).vertices)});
  const Pose X_WT = X[model.tool_link()];
  // An obstacle 0.2 m beyond the tool along its z axis.
  const BoundedScene scene({{"wall", MakeBoundedBody({ComputeConvexHull(BoxMesh({0.05, 0.05, 0.05}).vertices)}),
                             X_WT * MakePose({0, 0, 0.2})}});
  EXPECT_FALSE(RobotCollides(robot, X, scene));
  const HeldObject held{model.tool_link(), &cup, MakePose({0, 0, 0.16})};
  EXPECT_TRUE(RobotCollides(robot, X, scene, {}, {held}));
  // With a 5 cm margin the bare robot is still free, with 20 cm it is not.
  EXPECT_FALSE(RobotCollides(robot, X, scene, PredicateOptions{.margin = 0.05}));
  EXPECT_TRUE(RobotCollides(robot, X, scene, PredicateOptions{.margin = 0.2}));
}

// Inclusion is never "inside" when the exact body is not inside (random boxes in a box).
TEST(PredicatesTest, InclusionNeverClaimsInsideWhenNot) {
  std::mt19937 rng(8);
  const TriangleMesh container_mesh = BoxMesh({0.4, 0.3, 0.2});
  const ConvexSet container = {ComputeConvexHull(container_mesh.vertices)};
  int inside = 0, claimed = 0;
  const int n = PropertySamples(5000);
  for (int i = 0; i < n; ++i) {
    const TriangleMesh object = RandomObject(rng);
    const BoundedBody body = MakeBoundedBody({ComputeConvexHull(object.vertices)});
    const Pose X_WI = RandomPose(rng, {-0.25, -0.2, -0.15}, {0.25, 0.2, 0.15});
    bool truth = true;
    for (const auto& v : object.vertices) truth = truth && ConvexContains(container[0], X_WI * v, 0.0);
    const bool bounded = BodyInside(body, X_WI, container, Pose::Identity());
    inside += truth;
    claimed += bounded;
    if (bounded) {
      EXPECT_TRUE(truth) << i;
    }
    // Deeper than 1 cm inside: the bounded answer must be "inside" (ε-precise).
    bool deep = true;
    for (const auto& v : object.vertices) deep = deep && ConvexContains(container[0], X_WI * v, -0.01);
    if (deep) {
      EXPECT_TRUE(BodyInside(body, X_WI, container, Pose::Identity(), 0.0));
    }
    EXPECT_FALSE(BodyInside(body, X_WI, container, Pose::Identity(), 0.5));
  }
  EXPECT_GT(inside, n / 100);
  EXPECT_EQ(claimed, inside);  // exact convex models: bounded == exact
}

// A random object pose for inclusion: half around a random interior point of `container`
// (rejection sampling in its box with the ray-parity oracle), half within 5 cm of a
// random point of its surface (the borderline cases).
Pose PoseInOrNear(std::mt19937& rng, const TriangleMesh& container) {
  Aabb box;
  for (const Eigen::Vector3d& v : container.vertices) box.Extend({v, v});
  if (rng() % 2 == 0) {
    std::uniform_real_distribution<double> u(0, 1);
    const auto& t = container.triangles[rng() % container.triangles.size()];
    double a = u(rng), b = u(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const Eigen::Vector3d& p0 = container.vertices[t[0]];
    const Eigen::Vector3d p = p0 + a * (container.vertices[t[1]] - p0) + b * (container.vertices[t[2]] - p0);
    return RandomPose(rng, p - Eigen::Vector3d::Constant(0.05), p + Eigen::Vector3d::Constant(0.05));
  }
  for (;;) {
    const Pose X = RandomPose(rng, box.lo, box.hi);
    if (InsideMesh(container, X.translation())) return X;
  }
}

struct InclusionStats {
  int samples = 0, inside = 0, claimed = 0, false_inside = 0, deep = 0, deep_claimed = 0;
};

// Inclusion against an independent oracle: the object is inside the real container mesh
// iff all its vertices are (ray parity) and no triangles cross (FCL), as the containers
// have no cavities. Counts bounded "inside" without the oracle's (false_inside); with
// `deep_precision`, an object farther than ε from the container's surface must be
// reported inside.
InclusionStats RunInclusion(const TriangleMesh& container_mesh, const InclusionContainer& container,
                            int samples, std::uint32_t seed, bool deep_precision) {
  std::mt19937 rng(seed);
  const ExactMesh exact_container(container_mesh);
  InclusionStats st;
  for (int i = 0; i < samples; ++i) {
    TriangleMesh object = RandomObject(rng);
    for (Eigen::Vector3d& v : object.vertices) v *= 0.5;
    const Pose X = PoseInOrNear(rng, container_mesh);
    const ExactMesh exact_object(object);
    bool truth = !ExactCollide(exact_object, X, exact_container, Pose::Identity());
    for (std::size_t k = 0; k < object.vertices.size() && truth; ++k)
      truth = InsideMesh(container_mesh, X * object.vertices[k]);
    const bool bounded = BodyInside(MakeBoundedBody({ComputeConvexHull(object.vertices)}), X, container, Pose::Identity());
    ++st.samples;
    st.inside += truth;
    st.claimed += bounded;
    st.false_inside += bounded && !truth;
    if (truth && ExactDistance(exact_object, X, exact_container, Pose::Identity()) > container.epsilon + 1e-6) {
      ++st.deep;
      st.deep_claimed += bounded;
      if (deep_precision) {
        EXPECT_TRUE(bounded) << "sample " << i << ": deeper than ε inside, reported not inside";
      }
    }
  }
  if (std::getenv("KABOUM_PROPERTY_REPORT"))
    std::printf("inclusion trim %.3f: samples %d inside %d claimed %d false inside %d (deeper than trim: %d, claimed %d)\n",
                container.epsilon, st.samples, st.inside, st.claimed, st.false_inside, st.deep, st.deep_claimed);
  return st;
}

// Convex containers (exact hulls) trimmed by ε: never "inside" when the object is not, and
// always "inside" when it is more than ε inside (ε-precise).
TEST(PredicatesTest, InclusionInTrimmedConvexContainerIsOneSidedAndPrecise) {
  std::mt19937 rng(81);
  const int n = PropertySamples(2000);
  InclusionStats total;
  for (int c = 0; c < 5; ++c) {
    TriangleMesh container_mesh = RandomObject(rng);
    for (Eigen::Vector3d& v : container_mesh.vertices) v *= 3.0;
    const InclusionContainer container =
        MakeInclusionContainer({ComputeConvexHull(container_mesh.vertices)}, kEpsilon);
    const InclusionStats st = RunInclusion(container_mesh, container, n / 5, 82 + c, true);
    EXPECT_EQ(st.false_inside, 0);
    total.inside += st.inside;
    total.claimed += st.claimed;
  }
  EXPECT_GT(total.claimed, 0);
  EXPECT_GT(total.inside, total.claimed);  // the ε band: inside, but not certainly
}

// The generated arm's L, Z, T and dumbbell link prisms scaled up 3x, decomposed at
// ε_d = ε/2 through the loader: non-convex containers with right-angle concave edges.
RobotModel NonConvexContainers(const std::filesystem::path& folder) {
  std::string links;
  const char* names[] = {"base_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_3_link"};
  for (const char* name : names)
    links += std::string("<link name=\"") + name + "\"><collision><geometry><mesh filename=\"" +
             (testing::SourceDir() / "data/robots/ur_like_mesh/meshes" / (std::string(name) + ".obj")).string() +
             "\" scale=\"3 3 3\"/></geometry></collision></link>\n";
  std::string joints;
  for (std::size_t k = 1; k < std::size(names); ++k)
    joints += "<joint name=\"j" + std::to_string(k) + "\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"" +
              names[k] + "\"/></joint>\n";
  UrdfLoadOptions options;
  options.allowed_roots = {testing::SourceDir() / "data/robots"};
  options.cache_directory = testing_internal::TestCacheDir();
  options.decomposition_epsilon = LinkModelEpsilon(kEpsilon);
  return ParseUrdf("<robot name=\"containers\">\n" + links + joints + "</robot>\n", folder / "containers.urdf", options);
}

// Decomposed non-convex containers trimmed by ε = 2·ε_d ≥ √3·ε_d: never "inside" when the
// object is not.
TEST(PredicatesTest, InclusionInTrimmedDecompositionNeverClaimsInsideWhenNot) {
  testing::TempDir dir;
  const RobotModel containers = NonConvexContainers(dir.path());
  int claimed = 0, inside = 0;
  for (const Link& link : containers.links()) {
    SCOPED_TRACE(link.name);
    ASSERT_GT(link.convex.size(), 1u);
    const int n = PropertySamples(2000) / 5;
    const InclusionStats st = RunInclusion(link.mesh, MakeInclusionContainer(link.convex, kEpsilon), n, 90, false);
    EXPECT_EQ(st.false_inside, 0);
    claimed += st.claimed;
    inside += st.inside;
  }
  EXPECT_GT(claimed, inside / 4);  // not vacuous: many inside objects are recognised
}

// Bad trim depths are refused.
TEST(PredicatesTest, InclusionContainerRejectsBadEpsilon) {
  const ConvexSet box = {ComputeConvexHull(BoxMesh({0.2, 0.2, 0.2}).vertices)};
  EXPECT_THROW(MakeInclusionContainer(box, -0.01), InvalidArgument);
  EXPECT_THROW(MakeInclusionContainer(box, std::nan("")), InvalidArgument);
  EXPECT_TRUE(MakeInclusionContainer(box, 0.2).trimmed.empty());  // thinner than 2ε
  EXPECT_EQ(MakeInclusionContainer(box, 0.05).trimmed.size(), 1u);
}

// Distance bounds bracket the exact distance between convex bodies.
TEST(PredicatesTest, DistanceBoundsBracketExactDistance) {
  std::mt19937 rng(4);
  for (int i = 0; i < 300; ++i) {
    const TriangleMesh a = RandomObject(rng), b = RandomObject(rng);
    const Pose X_WA = RandomPose(rng, {-0.3, -0.3, -0.3}, {0.3, 0.3, 0.3});
    const Pose X_WB = RandomPose(rng, {-0.3, -0.3, -0.3}, {0.3, 0.3, 0.3});
    const double exact = ExactDistance(ExactMesh(a), X_WA, ExactMesh(b), X_WB);
    if (exact == 0) continue;
    const DistanceBounds d = BodiesDistance(MakeBoundedBody({ComputeConvexHull(a.vertices)}), X_WA,
                                            MakeBoundedBody({ComputeConvexHull(b.vertices)}), X_WB);
    EXPECT_LE(d.lower, exact + 1e-9);
    EXPECT_NEAR(d.upper, exact, 1e-6);
  }
}

}  // namespace
}  // namespace kaboum::geometry
