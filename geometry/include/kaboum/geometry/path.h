#pragma once
/// @file
/// Robot paths as joint-space polylines (the form ComputeSweptVolume consumes): straight
/// joint-space interpolation, waypoint chains, and Cartesian (operational-space) straight
/// lines with an orientation constraint — slerp to the goal orientation, or hold the start
/// orientation (e.g. keep a held glass upright) — solved by seeded IK at every step.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/ik.h"
#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// Configurations from `a` to `b` (both included) on the straight joint-space line, with no
/// joint moving more than `max_step` (rad or m, > 0) between consecutive entries. Throws
/// kaboum::InvalidArgument on size mismatch or a non-positive step.
std::vector<Eigen::VectorXd> InterpolateJoints(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                               double max_step);

/// The joint-space polyline through all `waypoints` (≥ 1), each segment interpolated as in
/// InterpolateJoints; shared endpoints appear once.
std::vector<Eigen::VectorXd> ChainWaypoints(const std::vector<Eigen::VectorXd>& waypoints,
                                            double max_step);

/// How the tool orientation evolves along a Cartesian path.
enum class OrientationMode {
  kSlerp,     ///< interpolate from the start to the goal orientation
  kConstant,  ///< keep the start orientation (the goal's rotation is ignored)
};

/// Options of PlanCartesianPath.
struct CartesianPathOptions {
  /// Largest tool translation between waypoints (m, > 0). Default 0.01.
  double max_translation_step = 0.01;
  /// Largest tool rotation between waypoints (rad, > 0). Default 0.05.
  double max_rotation_step = 0.05;
  OrientationMode orientation = OrientationMode::kSlerp;
  /// Refuse a step where any joint jumps more than this (rad; branch flips). Default 0.5.
  double max_joint_jump = 0.5;
  /// Per-step IK (seeded with the previous configuration; restarts are disabled so the path
  /// stays on one branch).
  IkOptions ik;
};

/// Outcome of PlanCartesianPath (an unreachable line is a result, not an exception).
struct CartesianPathResult {
  bool success = false;
  std::vector<Eigen::VectorXd> path;  ///< from q_start; on failure, the feasible prefix
  double fraction = 0.0;              ///< of the line achieved, in [0, 1]
  std::string failure;                ///< why it stopped, empty on success
};

/// A straight tool-frame line (in the robot base frame) from FK(q_start) to `X_BT_goal`.
/// Throws kaboum::InvalidArgument on a bad q_start size or non-positive steps.
CartesianPathResult PlanCartesianPath(const RobotModel& model, const Eigen::VectorXd& q_start,
                                      const Pose& X_BT_goal,
                                      const CartesianPathOptions& options = {});

}  // namespace kaboum::geometry
