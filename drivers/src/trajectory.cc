#include "kaboum/drivers/trajectory.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "kaboum/common/error.h"

namespace kaboum::drivers {
namespace {
constexpr double kPeakVelocity = 1.875;                  // max ds/dτ
constexpr double kPeakAcceleration = 5.773502691896258;  // max d²s/dτ² = 10/sqrt(3)

double S(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double Ds(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double Dds(double u) { return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u); }
}  // namespace

QuinticTrajectory QuinticTrajectory::Plan(const std::vector<std::vector<double>>& waypoints,
                                          const JointLimits& limits) {
  if (waypoints.empty()) throw InvalidArgument("QuinticTrajectory: no waypoints, expected >= 1");
  const std::size_t n = waypoints.front().size();
  if (n == 0) throw InvalidArgument("QuinticTrajectory: waypoints have 0 joints");
  if (limits.max_velocity.size() != n || limits.max_acceleration.size() != n) {
    throw InvalidArgument(
        "QuinticTrajectory: limits have " + std::to_string(limits.max_velocity.size()) + "/" +
        std::to_string(limits.max_acceleration.size()) + " entries, expected " + std::to_string(n));
  }
  for (std::size_t j = 0; j < n; ++j) {
    if (!(limits.max_velocity[j] > 0.0) || !(limits.max_acceleration[j] > 0.0) ||
        !std::isfinite(limits.max_velocity[j]) || !std::isfinite(limits.max_acceleration[j])) {
      throw InvalidArgument("QuinticTrajectory: joint " + std::to_string(j) +
                            " limits must be finite and > 0");
    }
  }
  QuinticTrajectory out;
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    if (waypoints[i].size() != n) {
      throw InvalidArgument("QuinticTrajectory: waypoint " + std::to_string(i) + " has " +
                            std::to_string(waypoints[i].size()) + " joints, expected " +
                            std::to_string(n));
    }
    for (double q : waypoints[i]) {
      if (!std::isfinite(q)) {
        throw InvalidArgument("QuinticTrajectory: waypoint " + std::to_string(i) +
                              " has a non-finite joint value");
      }
    }
  }
  out.waypoints_ = waypoints;
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i) {
    double t = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      const double d = std::abs(waypoints[i + 1][j] - waypoints[i][j]);
      t = std::max({t, kPeakVelocity * d / limits.max_velocity[j],
                    std::sqrt(kPeakAcceleration * d / limits.max_acceleration[j])});
    }
    out.durations_.push_back(t);
    out.total_ += t;
  }
  return out;
}

void QuinticTrajectory::Locate(double t, std::size_t* segment, double* tau) const {
  t = std::clamp(t, 0.0, total_);
  for (std::size_t i = 0; i < durations_.size(); ++i) {
    if (t <= durations_[i] || i + 1 == durations_.size()) {
      *segment = i;
      *tau = durations_[i] > 0.0 ? std::clamp(t / durations_[i], 0.0, 1.0) : 1.0;
      return;
    }
    t -= durations_[i];
  }
  *segment = 0;
  *tau = 1.0;
}

std::vector<double> QuinticTrajectory::Position(double t) const {
  if (durations_.empty()) return waypoints_.front();
  std::size_t i = 0;
  double u = 0.0;
  Locate(t, &i, &u);
  std::vector<double> q(num_joints());
  for (std::size_t j = 0; j < q.size(); ++j) {
    q[j] = waypoints_[i][j] + (waypoints_[i + 1][j] - waypoints_[i][j]) * S(u);
  }
  return q;
}

std::vector<double> QuinticTrajectory::Velocity(double t) const {
  std::vector<double> v(num_joints(), 0.0);
  if (durations_.empty()) return v;
  std::size_t i = 0;
  double u = 0.0;
  Locate(t, &i, &u);
  if (durations_[i] <= 0.0) return v;
  for (std::size_t j = 0; j < v.size(); ++j) {
    v[j] = (waypoints_[i + 1][j] - waypoints_[i][j]) * Ds(u) / durations_[i];
  }
  return v;
}

std::vector<double> QuinticTrajectory::Acceleration(double t) const {
  std::vector<double> a(num_joints(), 0.0);
  if (durations_.empty()) return a;
  std::size_t i = 0;
  double u = 0.0;
  Locate(t, &i, &u);
  if (durations_[i] <= 0.0) return a;
  for (std::size_t j = 0; j < a.size(); ++j) {
    a[j] = (waypoints_[i + 1][j] - waypoints_[i][j]) * Dds(u) / (durations_[i] * durations_[i]);
  }
  return a;
}

double QuinticTrajectory::Phase(double t) const {
  if (durations_.empty() || total_ <= 0.0) return 1.0;
  std::size_t i = 0;
  double u = 0.0;
  Locate(t, &i, &u);
  return (static_cast<double>(i) + S(u)) / static_cast<double>(durations_.size());
}

}  // namespace kaboum::drivers
