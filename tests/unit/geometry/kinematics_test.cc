#include "kaboum/geometry/kinematics.h"

#include <random>

#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

RobotModel UrLike() {
  return LoadUrdf(testing::SourceDir() / "data/robots/ur_like/ur_like.urdf",
                  UrdfLoadOptions{.tool_link = "tool0"});
}

Eigen::VectorXd RandomQ(const RobotModel& m, std::mt19937& rng) {
  Eigen::VectorXd q(m.num_dofs());
  for (int d = 0; d < m.num_dofs(); ++d)
    q[d] = std::uniform_real_distribution<double>(m.SamplingLower()[d], m.SamplingUpper()[d])(rng);
  return q;
}

// At q = 0 the UR-like tool0 sits where the UR5 DH parameters put it (independent oracle).
TEST(KinematicsTest, ZeroConfigurationMatchesUrDhGeometry) {
  const RobotModel m = UrLike();
  const Pose X_BT = ComputeToolPose(m, Eigen::VectorXd::Zero(6));
  // base_link is the UR base rotated by pi about z: the arm stretches along +x in base_link.
  EXPECT_NEAR(X_BT.translation().x(), 0.425 + 0.39225, 1e-9);
  EXPECT_NEAR(X_BT.translation().y(), 0.10915 + 0.0823, 1e-9);
  EXPECT_NEAR(X_BT.translation().z(), 0.089159 - 0.09465, 1e-9);
}

// Link poses from ComputeLinkPoses agree with ComputeToolPose and honour the base pose.
TEST(KinematicsTest, LinkPosesAgreeWithToolPoseAndBase) {
  const RobotModel m = UrLike();
  std::mt19937 rng(7);
  const Pose X_WB = MakePose({1, 2, 3}, {0.1, -0.2, 0.3});
  std::vector<Pose> X_WL;
  for (int i = 0; i < 50; ++i) {
    const Eigen::VectorXd q = RandomQ(m, rng);
    ComputeLinkPoses(m, X_WB, q, &X_WL);
    const Pose expected = X_WB * ComputeToolPose(m, q);
    EXPECT_LT(MeasurePoseDistance(X_WL[m.tool_link()], expected).translation, 1e-12);
    EXPECT_LT(MeasurePoseDistance(X_WL[m.tool_link()], expected).rotation, 1e-9);
  }
  EXPECT_THROW(ComputeToolPose(m, Eigen::VectorXd::Zero(5)), InvalidArgument);
}

// The geometric Jacobian matches central finite differences of FK.
TEST(KinematicsTest, JacobianMatchesFiniteDifferences) {
  const RobotModel m = UrLike();
  std::mt19937 rng(11);
  for (int i = 0; i < 20; ++i) {
    const Eigen::VectorXd q = RandomQ(m, rng);
    const Eigen::MatrixXd J = ComputeToolJacobian(m, q);
    const double h = 1e-6;
    for (int d = 0; d < 6; ++d) {
      Eigen::VectorXd qp = q, qm = q;
      qp[d] += h;
      qm[d] -= h;
      const Pose Xp = ComputeToolPose(m, qp), Xm = ComputeToolPose(m, qm);
      const Eigen::Vector3d v = (Xp.translation() - Xm.translation()) / (2 * h);
      const Eigen::AngleAxisd aa(Xp.linear() * Xm.linear().transpose());
      const Eigen::Vector3d w = aa.angle() * aa.axis() / (2 * h);
      EXPECT_LT((J.block<3, 1>(0, d) - v).norm(), 1e-6);
      EXPECT_LT((J.block<3, 1>(3, d) - w).norm(), 1e-6);
    }
  }
}

// Per-link reach bounds every piece vertex's distance from every axis that moves the link.
TEST(KinematicsTest, LinkReachBoundsDistanceToMovingAxes) {
  const RobotModel m = UrLike();
  std::mt19937 rng(5);
  std::vector<Pose> X;
  for (int i = 0; i < 100; ++i) {
    ComputeLinkPoses(m, Pose::Identity(), RandomQ(m, rng), &X);
    for (int l = 0; l < static_cast<int>(m.num_links()); ++l) {
      for (int d : m.dofs_moving(l)) {
        const Joint& j = m.joints()[m.joint_of_dof(d)];
        const Pose X_WJ = X[j.parent_link] * j.X_PJ;
        const Eigen::Vector3d axis = X_WJ.linear() * j.axis;
        for (const auto& piece : m.links()[l].convex) {
          for (const auto& v : piece.vertices) {
            const Eigen::Vector3d r = X[l] * v - X_WJ.translation();
            EXPECT_LE((r - r.dot(axis) * axis).norm(), m.link_reach(l) + 1e-12);
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace kaboum::geometry
