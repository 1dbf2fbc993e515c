#include "kaboum/geometry/robot_model.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numbers>
#include <sstream>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"

namespace kaboum::geometry {
namespace {

[[noreturn]] void Fail(const std::string& robot, const std::string& what) {
  throw InvalidArgument("robot '" + robot + "': " + what);
}

bool IsMoving(JointType t) { return t != JointType::kFixed; }

}  // namespace

RobotModel::RobotModel(std::string name, std::vector<Link> links, std::vector<Joint> joints,
                       const std::string& tool_link)
    : name_(std::move(name)), links_(std::move(links)), joints_(std::move(joints)) {
  const int n_links = static_cast<int>(links_.size());
  const int n_joints = static_cast<int>(joints_.size());
  if (n_links == 0) Fail(name_, "has no links (expected at least one <link>)");
  parent_joint_.assign(n_links, -1);
  std::vector<std::vector<int>> child_joints(n_links);
  for (int j = 0; j < n_joints; ++j) {
    const Joint& joint = joints_[j];
    if (joint.parent_link < 0 || joint.parent_link >= n_links || joint.child_link < 0 ||
        joint.child_link >= n_links)
      Fail(name_, "joint '" + joint.name + "' refers to a link index out of range [0, " +
                      std::to_string(n_links) + ")");
    if (joint.parent_link == joint.child_link)
      Fail(name_, "joint '" + joint.name + "' connects link '" + links_[joint.child_link].name +
                      "' to itself (kinematic loop)");
    if (parent_joint_[joint.child_link] >= 0)
      Fail(name_, "kinematic loop: link '" + links_[joint.child_link].name +
                      "' is the child of both joint '" + joints_[parent_joint_[joint.child_link]].name +
                      "' and joint '" + joint.name + "' (expected a tree)");
    parent_joint_[joint.child_link] = j;
    child_joints[joint.parent_link].push_back(j);
    if (std::isnan(joint.max_velocity) || joint.max_velocity <= 0)
      Fail(name_, "joint '" + joint.name + "' has velocity limit " + std::to_string(joint.max_velocity) +
                      " (expected > 0 rad/s or m/s, +inf for none)");
    if (!(joint.lower <= joint.upper))
      Fail(name_, "joint '" + joint.name + "' has lower limit " + std::to_string(joint.lower) +
                      " > upper limit " + std::to_string(joint.upper) + " (expected lower <= upper)");
    if (IsMoving(joint.type) && !(joint.axis.norm() > 1e-12))
      Fail(name_, "joint '" + joint.name + "' has a zero axis (expected a non-zero vector)");
    if (joint.mimic) {
      const int m = joint.mimic->joint;
      if (m < 0 || m >= n_joints || m == j)
        Fail(name_, "joint '" + joint.name + "' mimics a joint index out of range");
      if (joints_[m].mimic)
        Fail(name_, "joint '" + joint.name + "' mimics '" + joints_[m].name +
                        "', which is itself a mimic joint (expected an active joint)");
      if (!IsMoving(joint.type) || !IsMoving(joints_[m].type))
        Fail(name_, "mimic joint '" + joint.name + "' and its target must both be moving joints");
    }
  }
  for (Joint& joint : joints_) {
    if (IsMoving(joint.type)) joint.axis.normalize();
  }
  for (int l = 0; l < n_links; ++l) {
    if (parent_joint_[l] < 0) {
      if (root_link_ >= 0)
        Fail(name_, "has two root links '" + links_[root_link_].name + "' and '" + links_[l].name +
                        "' (expected exactly one link without a parent joint)");
      root_link_ = l;
    }
  }
  if (root_link_ < 0) Fail(name_, "kinematic loop: every link has a parent joint (no root link)");

  // Breadth-first from the root gives the topological joint order and exposes cycles that
  // are disconnected from the root.
  std::vector<int> depth(n_links, -1);
  std::deque<int> queue{root_link_};
  depth[root_link_] = 0;
  while (!queue.empty()) {
    const int l = queue.front();
    queue.pop_front();
    for (int j : child_joints[l]) {
      joint_order_.push_back(j);
      depth[joints_[j].child_link] = depth[l] + 1;
      queue.push_back(joints_[j].child_link);
    }
  }
  for (int l = 0; l < n_links; ++l) {
    if (depth[l] < 0)
      Fail(name_, "kinematic loop: link '" + links_[l].name + "' is not reachable from root '" +
                      links_[root_link_].name + "'");
  }

  joint_dof_.assign(n_joints, -1);
  for (int j : joint_order_) {
    if (IsMoving(joints_[j].type) && !joints_[j].mimic) {
      joint_dof_[j] = static_cast<int>(dof_joint_.size());
      dof_joint_.push_back(j);
    }
  }
  lower_.resize(num_dofs());
  upper_.resize(num_dofs());
  velocity_.resize(num_dofs());
  for (int d = 0; d < num_dofs(); ++d) {
    const Joint& joint = joints_[dof_joint_[d]];
    velocity_[d] = joint.max_velocity;
    const bool unbounded = joint.type == JointType::kContinuous;
    lower_[d] = unbounded ? -std::numeric_limits<double>::infinity() : joint.lower;
    upper_[d] = unbounded ? std::numeric_limits<double>::infinity() : joint.upper;
  }

  if (tool_link.empty()) {
    int best = root_link_;
    for (int l = 0; l < n_links; ++l) {
      if (child_joints[l].empty() && depth[l] > depth[best]) best = l;
    }
    tool_link_ = best;
  } else {
    tool_link_ = FindLink(tool_link);
    if (tool_link_ < 0) Fail(name_, "tool link '" + tool_link + "' does not exist");
  }

  // Per-link moving dofs and reach (conservative r_max of paper Eq. 2).
  dofs_moving_.assign(n_links, {});
  link_reach_.assign(n_links, 0.0);
  for (int l = 0; l < n_links; ++l) {
    std::vector<int> path;  // joints root -> l
    for (int c = l; parent_joint_[c] >= 0; c = joints_[parent_joint_[c]].parent_link)
      path.push_back(parent_joint_[c]);
    std::reverse(path.begin(), path.end());
    std::vector<int>& dofs = dofs_moving_[l];
    double reach = 0;
    bool seen_moving = false;
    Pose X_MC = Pose::Identity();  // current frame in the last moving joint's child frame
    for (int j : path) {
      const Joint& joint = joints_[j];
      X_MC = X_MC * joint.X_PJ;
      if (!IsMoving(joint.type)) continue;
      const int d = joint.mimic ? joint_dof_[joint.mimic->joint] : joint_dof_[j];
      if (std::find(dofs.begin(), dofs.end(), d) == dofs.end()) dofs.push_back(d);
      if (seen_moving) reach += X_MC.translation().norm();
      seen_moving = true;
      if (joint.type == JointType::kPrismatic) {
        double scale = joint.mimic ? std::abs(joint.mimic->multiplier) : 1.0;
        double offset = joint.mimic ? std::abs(joint.mimic->offset) : 0.0;
        const Joint& src = joint.mimic ? joints_[joint.mimic->joint] : joint;
        reach += scale * std::max(std::abs(src.lower), std::abs(src.upper)) + offset;
      }
      X_MC = Pose::Identity();
    }
    double radius = 0;
    for (const ConvexPolytope& piece : links_[l].convex)
      for (const Eigen::Vector3d& v : piece.vertices) radius = std::max(radius, (X_MC * v).norm());
    link_reach_[l] = seen_moving ? reach + radius : 0.0;
  }
  // Sort the IK chain / moving dofs ascending (root first is ascending in BFS order).
  for (auto& dofs : dofs_moving_) std::sort(dofs.begin(), dofs.end());

  // Self-collision pairs: count moving joints on the tree path between two links.
  auto moving_between = [&](int a, int b) {
    int count = 0;
    while (a != b) {
      int& deeper = depth[a] >= depth[b] ? a : b;
      const int j = parent_joint_[deeper];
      if (IsMoving(joints_[j].type)) ++count;
      deeper = joints_[j].parent_link;
    }
    return count;
  };
  for (int a = 0; a < n_links; ++a) {
    for (int b = a + 1; b < n_links; ++b) {
      const bool geometry = !links_[a].convex.empty() && !links_[b].convex.empty();
      if (!geometry || moving_between(a, b) <= 1)
        allowed_pairs_.emplace_back(a, b);
      else
        check_pairs_.emplace_back(a, b);
    }
  }
}

double RobotModel::convex_error() const {
  double worst = 0;
  for (const Link& link : links_) worst = std::max(worst, link.convex_error);
  return worst;
}

int RobotModel::FindLink(const std::string& link_name) const {
  for (std::size_t l = 0; l < links_.size(); ++l)
    if (links_[l].name == link_name) return static_cast<int>(l);
  return -1;
}

int RobotModel::FindJoint(const std::string& joint_name) const {
  for (std::size_t j = 0; j < joints_.size(); ++j)
    if (joints_[j].name == joint_name) return static_cast<int>(j);
  return -1;
}

Eigen::VectorXd RobotModel::SamplingLower() const {
  return lower_.cwiseMax(-std::numbers::pi);
}

Eigen::VectorXd RobotModel::SamplingUpper() const { return upper_.cwiseMin(std::numbers::pi); }

double RobotModel::JointValue(int joint, const Eigen::VectorXd& q) const {
  const Joint& j = joints_[joint];
  if (j.type == JointType::kFixed) return 0.0;
  if (j.mimic) return j.mimic->multiplier * q[joint_dof_[j.mimic->joint]] + j.mimic->offset;
  return q[joint_dof_[joint]];
}

}  // namespace kaboum::geometry
