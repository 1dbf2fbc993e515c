#include "kaboum/tamp/kinematics.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>
#include <urdf_parser/urdf_parser.h>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"

namespace kaboum::tamp {
namespace {

Pose ToPose(const urdf::Pose& p) {
  Pose X = Pose::Identity();
  X.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  X.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return X;
}

// Radius of the smallest origin-centred ball around the link frame enclosing a primitive.
double GeometryRadius(const LinkGeometry& g) {
  double r = 0;
  switch (g.shape.kind) {
    case Shape::Kind::kBox: r = 0.5 * g.shape.size.norm(); break;
    case Shape::Kind::kCylinder:
      r = std::hypot(g.shape.radius, 0.5 * g.shape.length);
      break;
    case Shape::Kind::kSphere: r = g.shape.radius; break;
  }
  return g.X_LG.translation().norm() + r;
}

std::vector<LinkGeometry> ReadGeometry(const urdf::Link& link, const std::string& file) {
  std::vector<LinkGeometry> out;
  for (const auto& c : link.collision_array) {
    if (!c || !c->geometry) continue;
    LinkGeometry g;
    g.X_LG = ToPose(c->origin);
    switch (c->geometry->type) {
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(*c->geometry);
        g.shape.kind = Shape::Kind::kBox;
        g.shape.size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& cy = static_cast<const urdf::Cylinder&>(*c->geometry);
        g.shape.kind = Shape::Kind::kCylinder;
        g.shape.radius = cy.radius;
        g.shape.length = cy.length;
        break;
      }
      case urdf::Geometry::SPHERE: {
        g.shape.kind = Shape::Kind::kSphere;
        g.shape.radius = static_cast<const urdf::Sphere&>(*c->geometry).radius;
        break;
      }
      default:
        throw InvalidArgument(file + ": link '" + link.name +
                              "': mesh collision geometry is not supported by the TAMP chain "
                              "model (expected box, cylinder or sphere)");
    }
    out.push_back(g);
  }
  return out;
}

}  // namespace

ChainRobot ChainRobot::LoadUrdf(const std::filesystem::path& path, const std::string& tool_link) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read URDF " + path.string());
  std::stringstream text;
  text << in.rdbuf();
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(text.str());
  if (!model) throw ParseError(SourceLocation{path.string(), 0, 0}, "not a valid URDF model");
  urdf::LinkConstSharedPtr tip;
  if (tool_link.empty()) {
    // Deepest leaf: follow first children from the root.
    tip = model->getRoot();
    while (!tip->child_joints.empty()) tip = model->getLink(tip->child_joints.front()->child_link_name);
  } else {
    tip = model->getLink(tool_link);
    if (!tip)
      throw InvalidArgument(path.string() + ": tool link '" + tool_link + "' not found");
  }
  std::vector<urdf::LinkConstSharedPtr> chain;
  for (auto l = tip; l; l = l->getParent()) chain.push_back(l);
  std::reverse(chain.begin(), chain.end());

  ChainRobot robot;
  robot.name_ = model->getName();
  robot.root_geometry_ = ReadGeometry(*chain.front(), path.string());
  double reach = 0;
  double geometry_radius = 0;
  for (const auto& g : robot.root_geometry_) geometry_radius = std::max(geometry_radius, GeometryRadius(g));
  for (std::size_t i = 1; i < chain.size(); ++i) {
    const urdf::Joint& uj = *chain[i]->parent_joint;
    ChainJoint j;
    j.name = uj.name;
    j.X_PJ = ToPose(uj.parent_to_joint_origin_transform);
    j.axis = Eigen::Vector3d(uj.axis.x, uj.axis.y, uj.axis.z);
    j.child_link = chain[i]->name;
    j.child_geometry = ReadGeometry(*chain[i], path.string());
    switch (uj.type) {
      case urdf::Joint::FIXED: j.type = ChainJoint::Type::kFixed; break;
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::CONTINUOUS: j.type = ChainJoint::Type::kRevolute; break;
      case urdf::Joint::PRISMATIC: j.type = ChainJoint::Type::kPrismatic; break;
      default:
        throw InvalidArgument(path.string() + ": joint '" + uj.name +
                              "' is floating or planar (expected fixed, revolute, continuous "
                              "or prismatic)");
    }
    if (j.type != ChainJoint::Type::kFixed) {
      if (j.axis.norm() < 1e-12)
        throw InvalidArgument(path.string() + ": joint '" + uj.name + "' has a zero axis");
      j.axis.normalize();
      j.dof = robot.num_dofs_++;
      if (uj.type != urdf::Joint::CONTINUOUS && uj.limits) {
        j.lower = uj.limits->lower;
        j.upper = uj.limits->upper;
      }
      if (j.lower > j.upper)
        throw InvalidArgument(path.string() + ": joint '" + uj.name + "' lower limit " +
                              std::to_string(j.lower) + " exceeds upper limit " +
                              std::to_string(j.upper));
    }
    reach += j.X_PJ.translation().norm();
    if (j.type == ChainJoint::Type::kPrismatic) reach += std::max(std::abs(j.lower), std::abs(j.upper));
    for (const auto& g : j.child_geometry) geometry_radius = std::max(geometry_radius, GeometryRadius(g));
    robot.joints_.push_back(std::move(j));
  }
  robot.reach_ = reach + geometry_radius;
  return robot;
}

void ChainRobot::RestrictLimits(const std::string& joint_name, double lower, double upper) {
  for (auto& j : joints_) {
    if (j.name != joint_name) continue;
    if (j.dof < 0) throw InvalidArgument("joint '" + joint_name + "' is fixed: it has no limits");
    if (lower < j.lower - 1e-12 || upper > j.upper + 1e-12 || lower > upper)
      throw InvalidArgument("joint '" + joint_name + "': limits [" + std::to_string(lower) + ", " +
                            std::to_string(upper) + "] must lie within [" + std::to_string(j.lower) +
                            ", " + std::to_string(j.upper) + "]");
    j.lower = lower;
    j.upper = upper;
    return;
  }
  throw InvalidArgument("robot '" + name_ + "' has no joint '" + joint_name + "'");
}

Eigen::VectorXd ChainRobot::lower() const {
  Eigen::VectorXd v(num_dofs_);
  for (const auto& j : joints_)
    if (j.dof >= 0) v[j.dof] = j.lower;
  return v;
}

Eigen::VectorXd ChainRobot::upper() const {
  Eigen::VectorXd v(num_dofs_);
  for (const auto& j : joints_)
    if (j.dof >= 0) v[j.dof] = j.upper;
  return v;
}

std::vector<Pose> ChainRobot::LinkPoses(const Pose& X_WB, const Eigen::VectorXd& q) const {
  KABOUM_DEMAND(q.size() == num_dofs_);
  std::vector<Pose> poses;
  poses.reserve(joints_.size() + 1);
  poses.push_back(X_WB);
  for (const auto& j : joints_) {
    Pose X = poses.back() * j.X_PJ;
    if (j.type == ChainJoint::Type::kRevolute) {
      X.rotate(Eigen::AngleAxisd(q[j.dof], j.axis));
    } else if (j.type == ChainJoint::Type::kPrismatic) {
      X.translate(q[j.dof] * j.axis);
    }
    poses.push_back(X);
  }
  return poses;
}

Pose ChainRobot::ToolPose(const Pose& X_WB, const Eigen::VectorXd& q) const {
  return LinkPoses(X_WB, q).back() * X_LT_;
}

IkResult ChainRobot::SolveIk(const Pose& X_WB, const Pose& X_WT, const Eigen::VectorXd& seed,
                             int restarts, std::mt19937& rng) const {
  const Eigen::VectorXd lo = lower(), hi = upper();
  IkResult result;
  const int n = num_dofs_;
  for (int attempt = 0; attempt <= restarts; ++attempt) {
    Eigen::VectorXd q(n);
    if (attempt == 0 && seed.size() == n) {
      q = seed;
    } else {
      for (int i = 0; i < n; ++i) {
        std::uniform_real_distribution<double> u(std::max(lo[i], -3.14159265358979),
                                                 std::min(hi[i], 3.14159265358979));
        q[i] = u(rng);
      }
    }
    for (int it = 0; it < 150; ++it) {
      ++result.iterations;
      const std::vector<Pose> poses = LinkPoses(X_WB, q);
      const Pose X_WT_q = poses.back() * X_LT_;
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = X_WT.translation() - X_WT_q.translation();
      const Eigen::AngleAxisd aa(X_WT.linear() * X_WT_q.linear().transpose());
      e.tail<3>() = aa.angle() * aa.axis();
      if (e.head<3>().norm() < 1e-4 && e.tail<3>().norm() < 1e-3) {
        result.found = true;
        result.q = q;
        return result;
      }
      Eigen::MatrixXd J(6, n);
      J.setZero();
      for (std::size_t k = 0; k < joints_.size(); ++k) {
        const ChainJoint& j = joints_[k];
        if (j.dof < 0) continue;
        const Pose& X_WJ = poses[k + 1];
        const Eigen::Vector3d a = X_WJ.linear() * j.axis;
        if (j.type == ChainJoint::Type::kRevolute) {
          J.block<3, 1>(0, j.dof) = a.cross(X_WT_q.translation() - X_WJ.translation());
          J.block<3, 1>(3, j.dof) = a;
        } else {
          J.block<3, 1>(0, j.dof) = a;
        }
      }
      // Damped least squares; the step is capped to keep the linearisation valid.
      const double lambda = 0.05;
      const Eigen::MatrixXd JJt = J * J.transpose() + lambda * lambda * Eigen::MatrixXd::Identity(6, 6);
      Eigen::VectorXd dq = J.transpose() * JJt.ldlt().solve(e);
      const double m = dq.cwiseAbs().maxCoeff();
      if (m > 0.3) dq *= 0.3 / m;
      q = (q + dq).cwiseMax(lo).cwiseMin(hi);
    }
  }
  return result;
}

}  // namespace kaboum::tamp
