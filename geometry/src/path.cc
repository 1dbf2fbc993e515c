#include "kaboum/geometry/path.h"

#include <algorithm>
#include <cmath>

#include "kaboum/common/error.h"
#include "kaboum/geometry/kinematics.h"

namespace kaboum::geometry {

std::vector<Eigen::VectorXd> InterpolateJoints(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                               double max_step) {
  if (a.size() != b.size())
    throw InvalidArgument("InterpolateJoints: endpoints have " + std::to_string(a.size()) + " and " +
                          std::to_string(b.size()) + " entries (expected equal)");
  if (!(max_step > 0)) throw InvalidArgument("InterpolateJoints: max_step is " + std::to_string(max_step) + ", expected > 0");
  const double span = a.size() ? (b - a).cwiseAbs().maxCoeff() : 0.0;
  const int n = std::max(1, static_cast<int>(std::ceil(span / max_step)));
  std::vector<Eigen::VectorXd> out;
  out.reserve(n + 1);
  for (int i = 0; i <= n; ++i) out.push_back(a + (static_cast<double>(i) / n) * (b - a));
  out.back() = b;
  return out;
}

std::vector<Eigen::VectorXd> ChainWaypoints(const std::vector<Eigen::VectorXd>& waypoints,
                                            double max_step) {
  if (waypoints.empty()) throw InvalidArgument("ChainWaypoints: no waypoints (expected >= 1)");
  std::vector<Eigen::VectorXd> out{waypoints.front()};
  for (std::size_t k = 1; k < waypoints.size(); ++k) {
    const auto segment = InterpolateJoints(waypoints[k - 1], waypoints[k], max_step);
    out.insert(out.end(), segment.begin() + 1, segment.end());
  }
  return out;
}

CartesianPathResult PlanCartesianPath(const RobotModel& model, const Eigen::VectorXd& q_start,
                                      const Pose& X_BT_goal, const CartesianPathOptions& options) {
  if (!(options.max_translation_step > 0) || !(options.max_rotation_step > 0))
    throw InvalidArgument("PlanCartesianPath: step sizes must be > 0");
  const Pose X0 = ComputeToolPose(model, q_start);  // throws on a bad size
  const Eigen::Quaterniond r0(X0.linear());
  const Eigen::Quaterniond r1 = options.orientation == OrientationMode::kSlerp
                                    ? Eigen::Quaterniond(X_BT_goal.linear())
                                    : r0;
  const double length = (X_BT_goal.translation() - X0.translation()).norm();
  const double angle = r0.angularDistance(r1);
  const int n = std::max({1, static_cast<int>(std::ceil(length / options.max_translation_step)),
                          static_cast<int>(std::ceil(angle / options.max_rotation_step))});
  CartesianPathResult result;
  result.path.push_back(q_start);
  IkOptions ik = options.ik;
  ik.max_restarts = 0;
  Eigen::VectorXd q = q_start;
  for (int i = 1; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    Pose X = Pose::Identity();
    X.translation() = X0.translation() + t * (X_BT_goal.translation() - X0.translation());
    X.linear() = r0.slerp(t, r1).toRotationMatrix();
    const IkResult r = SolveIk(model, X, q, ik);
    if (!r.success) {
      result.failure = "IK failed at step " + std::to_string(i) + " of " + std::to_string(n);
      return result;
    }
    if ((r.q - q).cwiseAbs().maxCoeff() > options.max_joint_jump) {
      result.failure = "joint jump above max_joint_jump at step " + std::to_string(i);
      return result;
    }
    q = r.q;
    result.path.push_back(q);
    result.fraction = t;
  }
  result.success = true;
  return result;
}

}  // namespace kaboum::geometry
