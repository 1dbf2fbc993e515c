#pragma once
/// @file
/// Forward kinematics and Jacobians on an immutable RobotModel. Results go into
/// caller-owned vectors so repeated queries do not allocate (Pinocchio's Model/Data split).
/// All functions are thread-safe for distinct output objects.

#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// Poses X_WL of every link in the world, given the base pose X_WB and configuration q.
/// Precondition: q.size() == model.num_dofs() (throws kaboum::InvalidArgument otherwise).
/// `X_WL` is resized to model.num_links(). O(num_joints).
void ComputeLinkPoses(const RobotModel& model, const Pose& X_WB, const Eigen::VectorXd& q,
                      std::vector<Pose>* X_WL);

/// Pose of the tool link in the base frame (X_BT). Throws like ComputeLinkPoses.
Pose ComputeToolPose(const RobotModel& model, const Eigen::VectorXd& q);

/// The 6 × num_dofs geometric Jacobian of the tool frame origin in the base frame: rows
/// 0–2 linear velocity (m/s per unit q̇), rows 3–5 angular velocity (rad/s). Columns of
/// dofs that do not move the tool are zero. Also returns the tool pose through `X_BT`
/// when it is not null.
Eigen::MatrixXd ComputeToolJacobian(const RobotModel& model, const Eigen::VectorXd& q,
                                    Pose* X_BT = nullptr);

/// True iff every entry of q lies within the model's joint limits (with `tolerance`).
bool WithinLimits(const RobotModel& model, const Eigen::VectorXd& q, double tolerance = 0.0);

}  // namespace kaboum::geometry
