#pragma once
/// @file
/// Robot models: an immutable kinematic tree of links and joints (Pinocchio-style model;
/// per-query data lives in kinematics.h). Each link carries its collision geometry twice:
/// the original triangles (for the exact baseline) and a bounding convex set (for the
/// bounded predicates), both in the link frame. Build one with LoadUrdf (urdf_loader.h) or
/// directly from links and joints.
///
/// Conventions: the child link frame of joint j is X_PC(q) = X_PJ * Motion(axis, q_j), where
/// X_PJ is the joint origin in the parent link frame and Motion is a rotation about `axis`
/// (revolute, continuous) or a translation along it (prismatic). Mimic joints follow
/// q_j = multiplier * q_m + offset. The configuration vector q holds one entry per *active*
/// joint (not fixed, not mimic) in topological order.

#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"
#include "kaboum/geometry/pose.h"

namespace kaboum::geometry {

/// The URDF joint kinds KABouM supports (floating and planar are rejected at load).
enum class JointType { kFixed, kRevolute, kContinuous, kPrismatic };

/// q_joint = multiplier * q_of(joint) + offset.
struct JointMimic {
  int joint = -1;  ///< index into RobotModel::joints() of the mimicked joint
  double multiplier = 1.0;
  double offset = 0.0;
};

/// One joint of the tree.
struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;
  int child_link = -1;
  Pose X_PJ = Pose::Identity();                       ///< joint frame in the parent link frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();    ///< unit, joint frame
  double lower = -std::numeric_limits<double>::infinity();  ///< rad or m; -inf if none
  double upper = std::numeric_limits<double>::infinity();   ///< rad or m; +inf if none
  /// Largest speed, rad/s or m/s (URDF <limit velocity>); +inf when the URDF gives none
  /// (no <limit>, or velocity 0, which URDF writers use for "unspecified").
  double max_velocity = std::numeric_limits<double>::infinity();
  std::optional<JointMimic> mimic;
};

/// One link: a name and its collision geometry in the link frame.
struct Link {
  std::string name;
  /// Original collision triangles (all collision elements merged), link frame.
  TriangleMesh mesh;
  /// Bounding convex pieces: their union encloses `mesh`. Link frame.
  ConvexSet convex;
  /// Upper bound (m) on how far the convex pieces stick out of `mesh` (Hausdorff, one
  /// sided), or +inf when unknown (e.g. the one-hull fallback on a non-convex link).
  double convex_error = 0.0;
};

/// An immutable robot: a tree of links connected by joints, with a tool link.
/// Thread safety: all members are const after construction; share freely.
class RobotModel {
 public:
  /// Validates and indexes the tree. `tool_link` empty picks the deepest leaf link.
  /// Throws kaboum::InvalidArgument naming the robot and the offending joint or link when
  /// indices are out of range, a link has two parents (kinematic loop), there is not
  /// exactly one root, a mimic refers to a missing/mimic joint, an axis is zero, or a
  /// joint's lower limit exceeds its upper limit.
  RobotModel(std::string name, std::vector<Link> links, std::vector<Joint> joints,
             const std::string& tool_link = "");

  const std::string& name() const { return name_; }
  const std::vector<Link>& links() const { return links_; }
  const std::vector<Joint>& joints() const { return joints_; }
  std::size_t num_links() const { return links_.size(); }
  /// Number of active joints, the length of q.
  int num_dofs() const { return static_cast<int>(dof_joint_.size()); }
  int root_link() const { return root_link_; }
  int tool_link() const { return tool_link_; }
  /// Joints in topological order (every joint after the one that carries its parent).
  const std::vector<int>& joint_order() const { return joint_order_; }
  /// The joint whose child is `link`, or -1 for the root.
  int parent_joint(int link) const { return parent_joint_[link]; }
  /// q index of joint j, or -1 for fixed and mimic joints.
  int dof_of_joint(int joint) const { return joint_dof_[joint]; }
  /// Joint index of q entry `dof`.
  int joint_of_dof(int dof) const { return dof_joint_[dof]; }
  /// Link index with that name, or -1.
  int FindLink(const std::string& link_name) const;
  /// Joint index with that name, or -1.
  int FindJoint(const std::string& joint_name) const;
  /// The largest Link::convex_error (m): how far any link's convex model may stick out of
  /// its triangles (+inf when some link's is unknown). O(links).
  double convex_error() const;

  /// Lower / upper limits of q (±inf for continuous joints).
  const Eigen::VectorXd& lower_limits() const { return lower_; }
  const Eigen::VectorXd& upper_limits() const { return upper_; }
  /// Velocity limits of q (rad/s or m/s, Joint::max_velocity of each active joint; +inf
  /// where the URDF gives none).
  const Eigen::VectorXd& velocity_limits() const { return velocity_; }
  /// Limits clamped to [-π, π] where infinite: the box random samples are drawn from.
  Eigen::VectorXd SamplingLower() const;
  Eigen::VectorXd SamplingUpper() const;
  /// The q value of joint j given the active configuration (resolves mimics).
  double JointValue(int joint, const Eigen::VectorXd& q) const;

  /// The q indices that move `link` (active joints on the path root → link, and the
  /// joints they drive through mimics), root first.
  const std::vector<int>& dofs_moving(int link) const { return dofs_moving_[link]; }
  /// Active q indices on the path root → tool link, root first (the IK chain).
  const std::vector<int>& tool_chain_dofs() const { return dofs_moving_[tool_link_]; }

  /// An upper bound r_max (m) on the distance of any point of `link`'s convex pieces from
  /// any joint axis that moves it, over all configurations (sum of joint-to-joint offsets
  /// along the chain plus the link's own radius; prismatic joints count their largest
  /// travel). Used for swept-volume discretisation (paper Eq. 2–3).
  double link_reach(int link) const { return link_reach_[link]; }

  /// Link pairs skipped by self-collision checks: pairs whose tree path crosses at most
  /// one moving joint (adjacent links, counting fixed joints as rigid), plus pairs with no
  /// geometry on either side. Sorted, first < second.
  const std::vector<std::pair<int, int>>& allowed_self_pairs() const { return allowed_pairs_; }
  /// Link pairs that self-collision checks do test (the complement of the allowed pairs
  /// among links that have convex pieces).
  const std::vector<std::pair<int, int>>& self_check_pairs() const { return check_pairs_; }

 private:
  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  int root_link_ = -1;
  int tool_link_ = -1;
  std::vector<int> joint_order_;
  std::vector<int> parent_joint_;
  std::vector<int> joint_dof_;
  std::vector<int> dof_joint_;
  Eigen::VectorXd lower_, upper_, velocity_;
  std::vector<std::vector<int>> dofs_moving_;
  std::vector<double> link_reach_;
  std::vector<std::pair<int, int>> allowed_pairs_;
  std::vector<std::pair<int, int>> check_pairs_;
};

/// Where a robot stands in a world: a shared immutable model and its base pose X_WB (the
/// pose of the model's root link in the world).
struct PlacedRobot {
  const RobotModel* model = nullptr;  ///< not owned; must outlive the PlacedRobot
  Pose X_WB = Pose::Identity();
};

}  // namespace kaboum::geometry
