#pragma once
/// @file
/// Rigid poses. A pose `X_AB` (Eigen::Isometry3d) maps coordinates in frame B to frame A:
/// p_A = X_AB * p_B. Units are metres and radians. Helpers here build poses from the URDF
/// convention (xyz + fixed-axis roll-pitch-yaw) and measure pose differences.

#include <Eigen/Geometry>

namespace kaboum::geometry {

/// A rigid transform; see the file comment for the X_AB naming convention.
using Pose = Eigen::Isometry3d;

/// R = Rz(yaw) * Ry(pitch) * Rx(roll): URDF's fixed-axis roll-pitch-yaw, radians.
inline Eigen::Matrix3d RotationFromRpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// The pose with translation `xyz` (m) and rotation RotationFromRpy(rpy) (rad).
inline Pose MakePose(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy = Eigen::Vector3d::Zero()) {
  Pose X = Pose::Identity();
  X.linear() = RotationFromRpy(rpy.x(), rpy.y(), rpy.z());
  X.translation() = xyz;
  return X;
}

/// The 6-vector error (translation m, rotation vector rad), both in frame A, that moves
/// `X_AC` onto `X_AB`: [p_B - p_C; log(R_B R_C^T)]. Zero iff the poses are equal.
inline Eigen::Matrix<double, 6, 1> PoseError(const Pose& X_AB, const Pose& X_AC) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = X_AB.translation() - X_AC.translation();
  const Eigen::AngleAxisd aa(X_AB.linear() * X_AC.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

/// Translation distance (m) and rotation angle (rad) between two poses.
struct PoseDistance {
  double translation = 0;
  double rotation = 0;
};

/// Both parts of the difference between two poses.
inline PoseDistance MeasurePoseDistance(const Pose& X_AB, const Pose& X_AC) {
  return {(X_AB.translation() - X_AC.translation()).norm(),
          Eigen::AngleAxisd(X_AB.linear() * X_AC.linear().transpose()).angle()};
}

}  // namespace kaboum::geometry
