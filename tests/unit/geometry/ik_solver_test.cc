#include "kaboum/geometry/ik.h"

#include <cstdlib>
#include <random>

#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/ik_ur.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

int Targets(int fallback) {
  if (const char* env = std::getenv("KABOUM_PROPERTY_SAMPLES")) return std::max(1, std::atoi(env) / 10);
  return fallback;
}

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

// Closed-form UR IK: every solution reproduces the target by FK to 1e-9, and the
// configuration that generated the target is among them (analytic vs ground truth).
void CheckUrClosedForm(const RobotModel& model, int targets) {
  const UrIkSolver solver(model, UrParameters::Ur5());
  std::mt19937 rng(17);
  int found_truth = 0, total_solutions = 0;
  for (int i = 0; i < targets; ++i) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    const Pose target = ComputeToolPose(model, q);
    const std::vector<Eigen::VectorXd> solutions = solver.Solve(target);
    ASSERT_FALSE(solutions.empty()) << i;
    EXPECT_LE(solutions.size(), 8u);
    total_solutions += static_cast<int>(solutions.size());
    bool truth = false;
    for (const Eigen::VectorXd& s : solutions) {
      const PoseDistance d = MeasurePoseDistance(ComputeToolPose(model, s), target);
      EXPECT_LE(d.translation, 1e-9);
      EXPECT_LE(d.rotation, 1e-9);
      Eigen::VectorXd diff = s - q;
      for (int k = 0; k < diff.size(); ++k) diff[k] = std::remainder(diff[k], 2 * 3.141592653589793);
      truth = truth || diff.cwiseAbs().maxCoeff() < 1e-6;
    }
    found_truth += truth;
  }
  // Generic targets have 8 solutions; the generating configuration is always recovered.
  EXPECT_EQ(found_truth, targets);
  EXPECT_GT(total_solutions, 7 * targets);
}

TEST(IkTest, UrClosedFormOnGeneratedRobot) { CheckUrClosedForm(UrLike(), Targets(2000)); }

// Same on the real UR5 URDF.
TEST(IkTest, UrClosedFormOnSharedUr5) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  CheckUrClosedForm(LoadUrdf(testing::SharedData("robots/ur5/urdf/ur5_robot.local.urdf"),
                             UrdfLoadOptions{.tool_link = "tool0"}),
                    Targets(2000));
}

// Unreachable targets give no solutions; mismatched DH parameters are refused.
TEST(IkTest, UrClosedFormRejectsUnreachableAndWrongParameters) {
  const RobotModel model = UrLike();
  const UrIkSolver solver(model, UrParameters::Ur5());
  EXPECT_TRUE(solver.Solve(MakePose({3.0, 0, 0})).empty());
  UrParameters wrong;
  wrong.a2 = -0.5;
  EXPECT_THROW(UrIkSolver(model, wrong), InvalidArgument);
  EXPECT_THROW(UrIkSolver(model, UrParameters::Ur5(), "nope"), InvalidArgument);
}

// Numeric IK succeeds on >= 99% of random reachable targets (FK of random q).
void CheckNumeric(const RobotModel& model, int targets, std::uint32_t seed) {
  std::mt19937 rng(seed);
  int success = 0;
  for (int i = 0; i < targets; ++i) {
    const Pose target = ComputeToolPose(model, RandomQ(model, rng));
    IkOptions options;
    options.seed = seed + static_cast<std::uint32_t>(i);
    const IkResult r = SolveIk(model, target, Eigen::VectorXd::Zero(model.num_dofs()).cwiseMax(model.lower_limits()).cwiseMin(model.upper_limits()), options);
    if (r.success) {
      ++success;
      EXPECT_TRUE(WithinLimits(model, r.q));
      const PoseDistance d = MeasurePoseDistance(ComputeToolPose(model, r.q), target);
      EXPECT_LE(d.translation, 1e-6);
      EXPECT_LE(d.rotation, 1e-6);
    }
  }
  ::testing::Test::RecordProperty(model.name() + "_success_per_mille", 1000 * success / targets);
  if (std::getenv("KABOUM_PROPERTY_REPORT"))
    std::printf("%s numeric IK: %d / %d targets solved\n", model.name().c_str(), success, targets);
  EXPECT_GE(success, 0.99 * targets);
}

TEST(IkTest, NumericOnGeneratedRobot) { CheckNumeric(UrLike(), Targets(500), 100); }

TEST(IkTest, NumericOnSharedUr5AndPanda) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  KABOUM_REQUIRE_SHARED_DATA("robots/panda");
  CheckNumeric(LoadUrdf(testing::SharedData("robots/ur5/urdf/ur5_robot.local.urdf"),
                        UrdfLoadOptions{.tool_link = "tool0"}),
               Targets(500), 200);
  CheckNumeric(LoadUrdf(testing::SharedData("robots/panda/urdf/panda.local.urdf"),
                        UrdfLoadOptions{.tool_link = "panda_hand"}),
               Targets(500), 300);
}

// Unreachable: reported as failure (not an exception); bad seed size throws.
TEST(IkTest, NumericUnreachableAndBadInput) {
  const RobotModel model = UrLike();
  IkOptions options;
  options.max_restarts = 3;
  EXPECT_FALSE(SolveIk(model, MakePose({3.0, 0, 0}), Eigen::VectorXd::Zero(6), options).success);
  EXPECT_FALSE(IsReachable(model, MakePose({3.0, 0, 0}), options));
  EXPECT_TRUE(IsReachable(model, ComputeToolPose(model, Eigen::VectorXd::Constant(6, 0.3))));
  EXPECT_THROW(SolveIk(model, Pose::Identity(), Eigen::VectorXd::Zero(5)), InvalidArgument);
  // Position-only target.
  options.position_only = true;
  options.max_restarts = 20;
  const IkResult r = SolveIk(model, MakePose({0.4, 0.2, 0.3}), Eigen::VectorXd::Zero(6), options);
  EXPECT_TRUE(r.success);
  EXPECT_LE((ComputeToolPose(model, r.q).translation() - Eigen::Vector3d(0.4, 0.2, 0.3)).norm(), 1e-6);
}

}  // namespace
}  // namespace kaboum::geometry
