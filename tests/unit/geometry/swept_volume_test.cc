#include "kaboum/geometry/swept_volume.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>

#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"
#include "robot_test_support.h"

namespace kaboum::geometry {
namespace {

int Samples(int fallback) {
  if (const char* env = std::getenv("KABOUM_PROPERTY_SAMPLES"))
    return std::max(1, std::atoi(env) / 100);
  return fallback;
}

RobotModel UrLike() {
  return LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf",
                  UrdfLoadOptions{.tool_link = "tool0"});
}

Eigen::VectorXd RandomQ(const RobotModel& m, std::mt19937& rng) {
  return testing_internal::RandomConfiguration(m, rng);
}

TriangleMesh Box(const Eigen::Vector3d& size) {
  std::vector<Eigen::Vector3d> c;
  for (int i = 0; i < 8; ++i)
    c.emplace_back((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                   (i & 4 ? 0.5 : -0.5) * size.z());
  return ConvexToMesh(ComputeConvexHull(c));
}

Pose RandomPose(std::mt19937& rng, const Eigen::Vector3d& c, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent);
  std::normal_distribution<double> n;
  Pose X = Pose::Identity();
  X.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  X.translation() = c + Eigen::Vector3d(u(rng), u(rng), u(rng));
  return X;
}

// Max distance of the true (densely sampled) piece vertices outside their own swept hull:
// the measured enclosure error of the discretisation (single-segment motion qa -> qb).
double MeasuredEnclosureError(const RobotModel& model, const SweptVolume& sv,
                              const Eigen::VectorXd& qa, const Eigen::VectorXd& qb) {
  double worst = 0;
  std::vector<Pose> X;
  const int kDense = 24;
  for (const SweptPiece& piece : sv.pieces) {
    const ConvexShape hull = MakeSweptShape(*piece.polytope, piece.X_W0, piece.X_W1);
    for (int i = 0; i <= kDense; ++i) {
      const double t = piece.s0 + (piece.s1 - piece.s0) * i / kDense;
      ComputeLinkPoses(model, Pose::Identity(), qa + t * (qb - qa), &X);
      for (const Eigen::Vector3d& v : piece.polytope->vertices) {
        ConvexPolytope point;
        point.vertices = {X[piece.link] * v};
        const double d = GjkDistance(hull, MakeShape(point, Pose::Identity())).distance_upper;
        worst = std::max(worst, d);
        EXPECT_LE(d, piece.margin + 1e-9) << "true swept point outside hull + margin";
      }
    }
  }
  return worst;
}

// A single configuration sweeps to the static robot: same answers as RobotCollides.
TEST(SweptVolumeTest, StationarySweepEqualsStaticRobot) {
  const RobotModel model = UrLike();
  const BoundedRobot robot(model);
  std::mt19937 rng(1);
  std::vector<Pose> X;
  for (int i = 0; i < 300; ++i) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    ComputeLinkPoses(model, Pose::Identity(), q, &X);
    const BoundedScene scene(
        {{"box", MakeBoundedBody({ComputeConvexHull(Box({0.1, 0.2, 0.1}).vertices)}),
          RandomPose(rng, X[rng() % X.size()].translation(), 0.2)}});
    const SweptVolume sv = ComputeSweptVolume(robot, Pose::Identity(), {q});
    EXPECT_EQ(sv.size(), robot.num_pieces());
    EXPECT_EQ(SweptCollides(sv, scene), RobotCollides(robot, X, scene));
  }
}

// A subset answers as the volume made of copies of its pieces: random motions, a random
// half of the pieces, random boxes (as one body and as a scene).
TEST(SweptVolumeTest, SubsetAnswersAsItsCopiedPieces) {
  const RobotModel model = UrLike();
  const BoundedRobot robot(model);
  std::mt19937 rng(7);
  std::vector<Pose> X;
  int hits = 0, misses = 0;
  for (int m = 0; m < 60; ++m) {
    const Eigen::VectorXd qa = RandomQ(model, rng), qb = RandomQ(model, rng);
    const SweptVolume sv = ComputeSweptVolume(robot, Pose::Identity(), {qa, qb});
    SweptSubset subset;
    SweptVolume copied;
    for (std::size_t i = 0; i < sv.pieces.size(); ++i) {
      if (rng() % 2) continue;
      subset.Add(sv, static_cast<std::uint32_t>(i));
      copied.pieces.push_back(sv.pieces[i]);
      copied.bounds.Extend(sv.pieces[i].box);
    }
    ASSERT_EQ(subset.size(), copied.size());
    ComputeLinkPoses(model, Pose::Identity(), 0.5 * (qa + qb), &X);
    for (int k = 0; k < 5; ++k) {
      const BoundedBody body = MakeBoundedBody({ComputeConvexHull(Box({0.1, 0.05, 0.2}).vertices)});
      const Pose X_WO = RandomPose(rng, X[rng() % X.size()].translation(), 0.3);
      const bool expected = SweptCollides(copied, body, X_WO);
      EXPECT_EQ(SweptCollides(sv, subset, body, X_WO), expected);
      const BoundedScene scene({{"box", body, X_WO}});
      EXPECT_EQ(SweptCollides(sv, subset, scene), SweptCollides(copied, scene));
      (expected ? hits : misses) += 1;
    }
  }
  EXPECT_GT(hits, 0);
  EXPECT_GT(misses, 0);
}

struct SweepStats {
  int motions = 0, exact_hits = 0, false_free = 0, false_collisions = 0;
  double max_false_distance = 0;
};

// Swept volume vs random box, exact = FCL at 1000 sub-steps on the original meshes. The ε
// budget: links within ε/2 (LinkModelEpsilon), path discretisation ε/2, so every false
// alarm has exact distance <= ε.
SweepStats RunSweepProperty(const RobotModel& model, int motions, std::uint32_t seed,
                            double epsilon) {
  const BoundedRobot robot(model);
  const ExactRobot exact(model);
  std::mt19937 rng(seed);
  SweepStats st;
  const double model_error = model.convex_error();
  EXPECT_LE(model_error, LinkModelEpsilon(epsilon)) << model.name();
  std::vector<Pose> X;
  std::vector<BoundingSphere> spheres;
  for (const Link& l : model.links())
    spheres.push_back(l.mesh.vertices.empty()
                          ? BoundingSphere{}
                          : ComputeBoundingSphere(ComputeConvexHull(l.mesh.vertices)));
  for (int m = 0; m < motions; ++m) {
    const Eigen::VectorXd qa = RandomQ(model, rng);
    Eigen::VectorXd qb = qa;
    for (int d = 0; d < model.num_dofs(); ++d)
      qb[d] += std::uniform_real_distribution<double>(-0.6, 0.6)(rng);
    qb = qb.cwiseMax(model.SamplingLower()).cwiseMin(model.SamplingUpper());
    ComputeLinkPoses(model, Pose::Identity(), 0.5 * (qa + qb), &X);
    const TriangleMesh box = Box({0.05 + 0.2 * (rng() % 100) / 100.0, 0.05, 0.1});
    const Pose X_WO = RandomPose(rng, X[1 + rng() % (X.size() - 1)].translation(), 0.3);
    const ExactMesh object(box);
    const BoundedBody body = MakeBoundedBody({ComputeConvexHull(box.vertices)});
    const SweptVolume sv = ComputeSweptVolume(robot, Pose::Identity(), {qa, qb},
                                              SweptVolumeOptions{.epsilon = epsilon});
    const bool bounded = SweptCollides(sv, body, X_WO);
    bool truth = false;
    double min_distance = std::numeric_limits<double>::infinity();
    const int kSteps = 1000;
    for (int i = 0; i <= kSteps && !truth; ++i) {
      ComputeLinkPoses(model, Pose::Identity(), qa + (static_cast<double>(i) / kSteps) * (qb - qa),
                       &X);
      for (int l = 0; l < static_cast<int>(model.num_links()); ++l) {
        if (!exact.link_mesh(l)) continue;
        // Cheap sphere pre-filter (independent of the code under test).
        const BoundingSphere& s = spheres[l];
        if ((X[l] * s.center - X_WO.translation()).norm() > s.radius + 0.2 + 0.05) continue;
        if (ExactCollide(*exact.link_mesh(l), X[l], object, X_WO)) {
          truth = true;
          break;
        }
        if (bounded)
          min_distance =
              std::min(min_distance, ExactDistance(*exact.link_mesh(l), X[l], object, X_WO));
      }
    }
    ++st.motions;
    st.exact_hits += truth;
    if (truth && !bounded) ++st.false_free;
    if (bounded && !truth) {
      ++st.false_collisions;
      st.max_false_distance = std::max(st.max_false_distance, min_distance);
      EXPECT_LE(min_distance, epsilon) << "motion " << m;
    }
  }
  if (std::getenv("KABOUM_PROPERTY_REPORT"))
    std::printf(
        "%s sweep eps=%.3f: motions %d exact hits %d false free %d false collisions %d max exact "
        "distance %.5f m\n",
        model.name().c_str(), epsilon, st.motions, st.exact_hits, st.false_free,
        st.false_collisions, st.max_false_distance);
  return st;
}

// Generated robot: swept volume never misses a collision of the densely sampled motion, and
// its false alarms are within ε of the real geometry.
TEST(SweptVolumeTest, UrLikeSweepIsOneSidedAgainstDenseSampling) {
  const SweepStats st = RunSweepProperty(UrLike(), Samples(80), 21, 0.02);
  EXPECT_EQ(st.false_free, 0);
  EXPECT_GT(st.exact_hits, st.motions / 10);
}

// Generated arm with non-convex link meshes, decomposed at ε/2: never a false free, false
// alarms within ε.
TEST(SweptVolumeTest, UrLikeMeshSweepIsEpsilonPrecise) {
  const SweepStats st = RunSweepProperty(
      testing_internal::LoadTestRobot(testing_internal::UrLikeMeshUrdf()), Samples(40), 23, 0.02);
  EXPECT_EQ(st.false_free, 0);
  EXPECT_GT(st.exact_hits, st.motions / 10);
}

// Real UR5 / Panda (default link model, decomposed at ε/2): never a false free, false
// alarms within ε.
TEST(SweptVolumeTest, SharedRobotsSweepIsEpsilonPrecise) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  KABOUM_REQUIRE_SHARED_DATA("robots/panda");
  for (const char* urdf :
       {"robots/ur5/urdf/ur5_robot.local.urdf", "robots/panda/urdf/panda.local.urdf"}) {
    const SweepStats st = RunSweepProperty(
        testing_internal::LoadTestRobot(testing::SharedData(urdf)), Samples(30), 22, 0.02);
    EXPECT_EQ(st.false_free, 0) << urdf;
  }
}

// Piece count grows like 1/sqrt(ε) and the measured enclosure error stays below ε/2.
TEST(SweptVolumeTest, CountGrowsLikeInverseSqrtEpsilon) {
  const RobotModel model = UrLike();
  const BoundedRobot robot(model);
  Eigen::VectorXd qa(6), qb(6);
  qa << 0.0, -1.2, 1.0, -1.4, -1.57, 0.0;
  qb << 1.2, -0.6, 0.4, -0.9, -1.0, 0.8;
  std::vector<std::size_t> counts;
  for (double eps : {0.05, 0.02, 0.01, 0.005}) {
    const SweptVolume sv =
        ComputeSweptVolume(robot, Pose::Identity(), {qa, qb}, SweptVolumeOptions{.epsilon = eps});
    const double err = MeasuredEnclosureError(model, sv, qa, qb);
    counts.push_back(sv.size());
    EXPECT_LE(err, eps / 2 + 1e-9);
    RecordProperty("count_eps_" + std::to_string(static_cast<int>(eps * 1000)) + "mm",
                   static_cast<int>(sv.size()));
    if (std::getenv("KABOUM_PROPERTY_REPORT"))
      std::printf("eps %.3f m: convex sets %zu, measured enclosure error %.6f m (bound %.4f)\n",
                  eps, sv.size(), err, eps / 2);
  }
  // 10x smaller ε -> about sqrt(10) = 3.2x more pieces (allow 2x..5x for ceil effects).
  const double ratio = static_cast<double>(counts[3]) / counts[0];
  EXPECT_GT(ratio, 2.0);
  EXPECT_LT(ratio, 5.0);
}

// Two robot motions: swept-vs-swept never misses a collision found by sampling both motions.
TEST(SweptVolumeTest, SweptVsSweptIsOneSided) {
  const RobotModel model = UrLike();
  const BoundedRobot robot(model);
  const ExactRobot exact(model);
  std::mt19937 rng(31);
  int hits = 0;
  for (int m = 0; m < Samples(30); ++m) {
    const Pose X_WB1 = MakePose({0.5 + 0.4 * (rng() % 100) / 100.0, 0, 0}, {0, 0, 3.14159});
    // Near-horizontal arms panning towards each other: contact is common but not certain.
    auto start = [&] {
      Eigen::VectorXd q = 0.3 * RandomQ(model, rng) / 3.14159;
      q[0] = RandomQ(model, rng)[0];
      return q;
    };
    const Eigen::VectorXd a0 = start(), b0 = start();
    Eigen::VectorXd a1 = a0, b1 = b0;
    a1[0] += 1.0;
    b1[0] -= 1.0;
    const SweptVolume sa =
        ComputeSweptVolume(robot, Pose::Identity(), {a0, a1}, SweptVolumeOptions{.epsilon = 0.02});
    const SweptVolume sb =
        ComputeSweptVolume(robot, X_WB1, {b0, b1}, SweptVolumeOptions{.epsilon = 0.02});
    const bool bounded = SweptCollides(sa, sb);
    bool truth = false;
    const int kSteps = 25;
    std::vector<std::vector<Pose>> XA(kSteps + 1), XB(kSteps + 1);
    for (int i = 0; i <= kSteps; ++i) {
      const double t = static_cast<double>(i) / kSteps;
      ComputeLinkPoses(model, Pose::Identity(), a0 + t * (a1 - a0), &XA[i]);
      ComputeLinkPoses(model, X_WB1, b0 + t * (b1 - b0), &XB[i]);
    }
    for (int i = 0; i <= kSteps && !truth; ++i)
      for (int j = 0; j <= kSteps && !truth; ++j)
        for (int la = 0; la < 7 && !truth; ++la)
          for (int lb = 0; lb < 7 && !truth; ++lb)
            if ((XA[i][la].translation() - XB[j][lb].translation()).norm() < 0.9)
              truth =
                  ExactCollide(*exact.link_mesh(la), XA[i][la], *exact.link_mesh(lb), XB[j][lb]);
    hits += truth;
    if (truth) {
      EXPECT_TRUE(bounded) << m;
    }
  }
  EXPECT_GT(hits, 0);
  RecordProperty("exact_hits", hits);
}

// A held object sweeps with its link; bad options are rejected.
TEST(SweptVolumeTest, HeldObjectAndBadInput) {
  const RobotModel model = UrLike();
  const BoundedRobot robot(model);
  Eigen::VectorXd qa = Eigen::VectorXd::Zero(6), qb = qa;
  qb[0] = 0.5;
  std::vector<Pose> X;
  ComputeLinkPoses(model, Pose::Identity(), qa, &X);
  const BoundedBody rod = MakeBoundedBody({ComputeConvexHull(Box({0.02, 0.02, 0.3}).vertices)});
  const HeldObject held{model.tool_link(), &rod, MakePose({0, 0, 0.15})};
  // An obstacle on the held rod's path but beyond the arm.
  Eigen::VectorXd qm = 0.5 * (qa + qb);
  ComputeLinkPoses(model, Pose::Identity(), qm, &X);
  const Pose X_WO = X[model.tool_link()] * MakePose({0, 0, 0.28});
  const BoundedBody obstacle =
      MakeBoundedBody({ComputeConvexHull(Box({0.03, 0.03, 0.03}).vertices)});
  EXPECT_FALSE(
      SweptCollides(ComputeSweptVolume(robot, Pose::Identity(), {qa, qb}), obstacle, X_WO));
  EXPECT_TRUE(SweptCollides(ComputeSweptVolume(robot, Pose::Identity(), {qa, qb}, {}, {held}),
                            obstacle, X_WO));
  EXPECT_THROW(
      ComputeSweptVolume(robot, Pose::Identity(), {qa, qb}, SweptVolumeOptions{.epsilon = 0}),
      InvalidArgument);
  EXPECT_THROW(ComputeSweptVolume(robot, Pose::Identity(), {Eigen::VectorXd::Zero(5)}),
               InvalidArgument);
  EXPECT_THROW(ComputeSweptVolume(robot, Pose::Identity(), {}), InvalidArgument);
}

}  // namespace
}  // namespace kaboum::geometry
