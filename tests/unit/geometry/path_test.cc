#include "kaboum/geometry/path.h"

#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

RobotModel UrLike() {
  return LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf",
                  UrdfLoadOptions{.tool_link = "tool0"});
}

Eigen::VectorXd Home() {
  Eigen::VectorXd q(6);
  q << 0.0, -1.2, 1.2, -1.57, -1.57, 0.0;
  return q;
}

// Joint interpolation keeps every step within max_step and hits both endpoints exactly.
TEST(PathTest, JointInterpolationRespectsStep) {
  Eigen::VectorXd a = Eigen::VectorXd::Zero(3), b(3);
  b << 1.0, -0.35, 0.2;
  const auto path = InterpolateJoints(a, b, 0.1);
  ASSERT_EQ(path.size(), 11u);
  EXPECT_EQ(path.front(), a);
  EXPECT_EQ(path.back(), b);
  for (std::size_t i = 1; i < path.size(); ++i) EXPECT_LE((path[i] - path[i - 1]).cwiseAbs().maxCoeff(), 0.1 + 1e-12);
  EXPECT_THROW(InterpolateJoints(a, Eigen::VectorXd::Zero(2), 0.1), InvalidArgument);
  EXPECT_THROW(InterpolateJoints(a, b, 0.0), InvalidArgument);
}

// A waypoint chain passes through every waypoint once.
TEST(PathTest, WaypointChainPassesThroughWaypoints) {
  std::vector<Eigen::VectorXd> w(3, Eigen::VectorXd::Zero(2));
  w[1] << 0.5, 0.0;
  w[2] << 0.5, 0.5;
  const auto path = ChainWaypoints(w, 0.1);
  EXPECT_EQ(path.size(), 11u);
  EXPECT_EQ(path[5], w[1]);
  EXPECT_EQ(path.back(), w[2]);
}

// Cartesian line with constant orientation: every waypoint's tool origin lies on the line
// and the tool orientation stays the start orientation (a held object stays upright).
TEST(PathTest, CartesianLineKeepsOrientation) {
  const RobotModel model = UrLike();
  const Pose X0 = ComputeToolPose(model, Home());
  const Pose goal = MakePose(X0.translation() + Eigen::Vector3d(0.1, -0.15, 0.1), {0.5, 0.2, 0.1});
  CartesianPathOptions options;
  options.orientation = OrientationMode::kConstant;
  const CartesianPathResult r = PlanCartesianPath(model, Home(), goal, options);
  ASSERT_TRUE(r.success) << r.failure;
  EXPECT_EQ(r.fraction, 1.0);
  const Eigen::Vector3d p0 = X0.translation(), p1 = goal.translation();
  for (const Eigen::VectorXd& q : r.path) {
    const Pose X = ComputeToolPose(model, q);
    const Eigen::Vector3d p = X.translation();
    const double t = std::clamp((p - p0).dot(p1 - p0) / (p1 - p0).squaredNorm(), 0.0, 1.0);
    EXPECT_LE((p0 + t * (p1 - p0) - p).norm(), 1e-5);
    EXPECT_LE(MeasurePoseDistance(X, X0).rotation, 1e-5);
  }
  EXPECT_LE((ComputeToolPose(model, r.path.back()).translation() - p1).norm(), 1e-5);
}

// Slerp mode reaches the goal orientation; an unreachable goal fails with a prefix.
TEST(PathTest, CartesianSlerpAndUnreachable) {
  const RobotModel model = UrLike();
  const Pose X0 = ComputeToolPose(model, Home());
  Pose goal = X0;
  goal.translation() += Eigen::Vector3d(0.0, 0.1, -0.05);
  goal.linear() = X0.linear() * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const CartesianPathResult r = PlanCartesianPath(model, Home(), goal);
  ASSERT_TRUE(r.success) << r.failure;
  EXPECT_LE(MeasurePoseDistance(ComputeToolPose(model, r.path.back()), goal).rotation, 1e-5);
  const CartesianPathResult far = PlanCartesianPath(model, Home(), MakePose({3.0, 0, 0.3}));
  EXPECT_FALSE(far.success);
  EXPECT_FALSE(far.failure.empty());
  EXPECT_LT(far.fraction, 1.0);
  EXPECT_GE(far.path.size(), 1u);
}

}  // namespace
}  // namespace kaboum::geometry
