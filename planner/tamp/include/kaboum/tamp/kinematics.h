#pragma once
/// @file
/// Serial-chain robots for the TAMP binding, read from URDF files whose collision elements
/// are primitives (box, cylinder, sphere): forward kinematics, a geometric Jacobian and a
/// numeric damped-least-squares IK with seeded random restarts. Mobile manipulators are
/// chains whose first joints are prismatic (x, y) and revolute (yaw).
///
/// Frames: link poses are X_WL, world frame, given the robot's base pose X_WB. Units SI.
/// Thread safety: a ChainRobot is immutable after loading; every query is const.

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kaboum/tamp/scene.h"

namespace kaboum::tamp {

/// One collision primitive of a link, in the link frame.
struct LinkGeometry {
  Shape shape;
  Pose X_LG = Pose::Identity();
};

/// One moving (or fixed) joint of the chain and the link it carries.
struct ChainJoint {
  std::string name;
  enum class Type { kFixed, kRevolute, kPrismatic } type = Type::kFixed;
  Pose X_PJ = Pose::Identity();  ///< joint frame in the parent link frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double lower = -3.14159265358979;
  double upper = 3.14159265358979;
  int dof = -1;  ///< index in q, -1 for fixed
  std::string child_link;
  std::vector<LinkGeometry> child_geometry;
};

/// The result of one IK query.
struct IkResult {
  bool found = false;
  Eigen::VectorXd q;
  int iterations = 0;
};

/// A serial kinematic chain from root link to tool link.
class ChainRobot {
 public:
  /// Loads the chain root → `tool_link` (empty: the deepest leaf) from a URDF file.
  /// Throws IoError if unreadable, ParseError if not URDF, InvalidArgument for floating or
  /// planar joints, mesh collision geometry, or an unknown tool link (named).
  static ChainRobot LoadUrdf(const std::filesystem::path& path, const std::string& tool_link);

  const std::string& name() const { return name_; }
  int num_dofs() const { return num_dofs_; }
  const std::vector<ChainJoint>& joints() const { return joints_; }
  const std::vector<LinkGeometry>& root_geometry() const { return root_geometry_; }
  /// Narrows joint `joint_name`'s limits to [lower, upper]. Throws InvalidArgument for an
  /// unknown or fixed joint or limits outside the current ones.
  void RestrictLimits(const std::string& joint_name, double lower, double upper);
  Eigen::VectorXd lower() const;
  Eigen::VectorXd upper() const;
  /// Largest distance (m) of any collision geometry point from any joint axis moving it
  /// (a bound used for swept-volume sampling, paper Eq. 2–3).
  double reach() const { return reach_; }

  /// Link poses X_WL for the root link (index 0) and each joint's child (index j+1).
  /// Precondition: q.size() == num_dofs() (KABOUM_DEMAND).
  std::vector<Pose> LinkPoses(const Pose& X_WB, const Eigen::VectorXd& q) const;
  /// The tool pose X_WT.
  Pose ToolPose(const Pose& X_WB, const Eigen::VectorXd& q) const;

  /// Finds q within the joint limits with ToolPose(q) = X_WT (within 1e-4 m and 1e-3 rad),
  /// starting at `seed` and then from `restarts` random configurations drawn from `rng`.
  IkResult SolveIk(const Pose& X_WB, const Pose& X_WT, const Eigen::VectorXd& seed,
                   int restarts, std::mt19937& rng) const;

 private:
  std::string name_;
  std::vector<LinkGeometry> root_geometry_;
  std::vector<ChainJoint> joints_;
  int num_dofs_ = 0;
  double reach_ = 0;
  Pose X_LT_ = Pose::Identity();  // tool frame in the last chain link (identity)
};

}  // namespace kaboum::tamp
