#pragma once
/// @file
/// Numeric inverse kinematics for any chain (root → tool link): damped least squares with
/// Levenberg–Marquardt damping adaptation, joint limits (clamping), and seeded random
/// restarts. Also the reachability predicate x ∈ Im(FK(r)). For UR-type arms ik_ur.h gives
/// all closed-form solutions.

#include <cstdint>

#include <Eigen/Core>

#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// Options of SolveIk.
struct IkOptions {
  /// Accept when the tool position error ≤ this (m). Default 1e-6.
  double position_tolerance = 1e-6;
  /// Accept when the tool rotation error ≤ this (rad). Default 1e-6.
  double orientation_tolerance = 1e-6;
  /// Ignore orientation (position-only targets). Default false.
  bool position_only = false;
  /// Iterations per attempt (default 100) and attempts after the seed (default 50), each
  /// from a random configuration drawn uniformly within the sampling limits.
  int max_iterations = 100;
  int max_restarts = 50;
  /// Initial damping λ (LM-adapted per iteration). Default 1e-3.
  double damping = 1e-3;
  /// Largest joint step per iteration (rad or m). Default 0.5.
  double max_step = 0.5;
  /// Seed of the restart generator: equal seeds give equal results. Default 1.
  std::uint32_t seed = 1;
};

/// Outcome of SolveIk. `q` is the best configuration found (within limits) even on failure.
struct IkResult {
  bool success = false;
  Eigen::VectorXd q;
  double position_error = 0.0;     ///< m
  double orientation_error = 0.0;  ///< rad
  int iterations = 0;              ///< total over all attempts
  int attempts = 0;
};

/// Finds q with ComputeToolPose(model, q) ≈ X_BT (tool pose in the robot's base frame).
/// Only the tool-chain dofs move; other entries keep their `seed` values. Unreachable targets
/// are a result (success = false), not an exception. Throws kaboum::InvalidArgument if
/// seed.size() != model.num_dofs() or a tolerance is not positive. Thread safe.
IkResult SolveIk(const RobotModel& model, const Pose& X_BT, const Eigen::VectorXd& seed,
                 const IkOptions& options = {});

/// Reachability predicate: whether SolveIk succeeds from the zero configuration (clamped
/// into the limits).
bool IsReachable(const RobotModel& model, const Pose& X_BT, const IkOptions& options = {});

}  // namespace kaboum::geometry
