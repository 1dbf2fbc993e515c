#include "kaboum/geometry/kinematics.h"

#include <string>

#include "kaboum/common/error.h"

namespace kaboum::geometry {
namespace {

void CheckSize(const RobotModel& model, const Eigen::VectorXd& q) {
  if (q.size() != model.num_dofs())
    throw InvalidArgument("robot '" + model.name() + "': configuration has " +
                          std::to_string(q.size()) + " entries, expected " +
                          std::to_string(model.num_dofs()));
}

Pose JointMotion(const Joint& joint, double value) {
  Pose M = Pose::Identity();
  switch (joint.type) {
    case JointType::kRevolute:
    case JointType::kContinuous:
      M.linear() = Eigen::AngleAxisd(value, joint.axis).toRotationMatrix();
      break;
    case JointType::kPrismatic:
      M.translation() = value * joint.axis;
      break;
    case JointType::kFixed:
      break;
  }
  return M;
}

}  // namespace

void ComputeLinkPoses(const RobotModel& model, const Pose& X_WB, const Eigen::VectorXd& q,
                      std::vector<Pose>* X_WL) {
  CheckSize(model, q);
  X_WL->resize(model.num_links());
  (*X_WL)[model.root_link()] = X_WB;
  const auto& joints = model.joints();
  for (int j : model.joint_order()) {
    const Joint& joint = joints[j];
    (*X_WL)[joint.child_link] =
        (*X_WL)[joint.parent_link] * joint.X_PJ * JointMotion(joint, model.JointValue(j, q));
  }
}

Pose ComputeToolPose(const RobotModel& model, const Eigen::VectorXd& q) {
  CheckSize(model, q);
  // Walk only the chain root -> tool.
  Pose X = Pose::Identity();
  std::vector<int> path;
  for (int l = model.tool_link(); model.parent_joint(l) >= 0;
       l = model.joints()[model.parent_joint(l)].parent_link)
    path.push_back(model.parent_joint(l));
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const Joint& joint = model.joints()[*it];
    X = X * joint.X_PJ * JointMotion(joint, model.JointValue(*it, q));
  }
  return X;
}

Eigen::MatrixXd ComputeToolJacobian(const RobotModel& model, const Eigen::VectorXd& q,
                                    Pose* X_BT) {
  CheckSize(model, q);
  std::vector<int> path;
  for (int l = model.tool_link(); model.parent_joint(l) >= 0;
       l = model.joints()[model.parent_joint(l)].parent_link)
    path.push_back(model.parent_joint(l));
  Pose X = Pose::Identity();
  // Joint axes and origins in the base frame, then the tool position.
  std::vector<Eigen::Vector3d> axes, origins;
  std::vector<int> path_joints;
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const Joint& joint = model.joints()[*it];
    X = X * joint.X_PJ;
    if (joint.type != JointType::kFixed) {
      axes.push_back(X.linear() * joint.axis);
      origins.push_back(X.translation());
      path_joints.push_back(*it);
    }
    X = X * JointMotion(joint, model.JointValue(*it, q));
  }
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, model.num_dofs());
  const Eigen::Vector3d p = X.translation();
  for (std::size_t k = 0; k < path_joints.size(); ++k) {
    const Joint& joint = model.joints()[path_joints[k]];
    const int dof = joint.mimic ? model.dof_of_joint(joint.mimic->joint)
                                : model.dof_of_joint(path_joints[k]);
    const double scale = joint.mimic ? joint.mimic->multiplier : 1.0;
    if (joint.type == JointType::kPrismatic) {
      J.block<3, 1>(0, dof) += scale * axes[k];
    } else {
      J.block<3, 1>(0, dof) += scale * axes[k].cross(p - origins[k]);
      J.block<3, 1>(3, dof) += scale * axes[k];
    }
  }
  if (X_BT) *X_BT = X;
  return J;
}

bool WithinLimits(const RobotModel& model, const Eigen::VectorXd& q, double tolerance) {
  CheckSize(model, q);
  for (int d = 0; d < model.num_dofs(); ++d) {
    if (q[d] < model.lower_limits()[d] - tolerance || q[d] > model.upper_limits()[d] + tolerance)
      return false;
  }
  return true;
}

}  // namespace kaboum::geometry
