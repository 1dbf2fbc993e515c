#pragma once
/// @file
/// Closed-form inverse kinematics for UR-type 6R arms (UR3/5/10 DH layout: shoulder offset,
/// two parallel elbow axes, spherical-ish wrist with offsets d4, d5, d6), the standard
/// analytic solution giving up to 8 solutions, each verified by forward kinematics.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// UR DH parameters (m): a = [0, a2, a3, 0, 0, 0], d = [d1, 0, 0, d4, d5, d6],
/// α = [π/2, 0, 0, π/2, −π/2, 0].
struct UrParameters {
  double d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823;
  /// The UR5 (the defaults).
  static UrParameters Ur5() { return {}; }
};

/// Flange pose in the DH base frame for DH joint angles θ (6).
Pose UrForwardKinematics(const UrParameters& p, const Eigen::Matrix<double, 6, 1>& theta);

/// All-solutions IK bound to a RobotModel whose tool chain is a UR arm.
class UrIkSolver {
 public:
  /// `dh_base_link`: the model link that is the DH base frame (ROS: "base");
  /// `flange_link`: the link at the DH flange (ROS: "tool0"). The model's tool link must be
  /// rigidly attached to the flange. Throws kaboum::InvalidArgument if a link is missing,
  /// the tool chain does not have 6 revolute dofs, or the model's FK disagrees with the DH
  /// parameters (checked on random configurations to 1e-9).
  UrIkSolver(const RobotModel& model, const UrParameters& parameters,
             const std::string& dh_base_link = "base", const std::string& flange_link = "tool0");

  /// Every solution q (model configuration vector) with FK(q) = X_BT to 1e-9 m / rad, joint
  /// values wrapped into the joint limits (a solution with no in-limit representative is
  /// dropped). Non-chain dofs are 0. Empty when unreachable. Thread safe; ≤ 8 solutions.
  std::vector<Eigen::VectorXd> Solve(const Pose& X_BT) const;

 private:
  const RobotModel* model_;
  UrParameters p_;
  Pose X_RD_;  // DH base in the model root frame
  Pose X_FT_;  // model tool link in the flange frame
  Pose X_DR_;  // inverses of the two, cached
  Pose X_TF_;
  std::vector<int> chain_;
};

}  // namespace kaboum::geometry
