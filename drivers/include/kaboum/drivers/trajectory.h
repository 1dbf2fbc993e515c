#pragma once
/// @file
/// Time-parameterised joint trajectories: rest-to-rest quintic polynomial segments through
/// waypoints (position, velocity and acceleration continuous; zero velocity and acceleration
/// at every waypoint), each segment as short as the joint velocity/acceleration limits allow.
/// For s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ the peak |ds/dt| is 1.875/T and the peak |d²s/dt²| is
/// (10/√3)/T², so a segment moving joint j by Δ_j takes
/// T = max_j max(1.875 |Δ_j| / v_j, sqrt(5.7735 |Δ_j| / a_j)).

#include <vector>

namespace kaboum::drivers {

/// Joint-space limits, one entry per joint (rad/s, rad/s²; or m/s, m/s² for prismatic).
struct JointLimits {
  std::vector<double> max_velocity;
  std::vector<double> max_acceleration;
};

/// A piecewise quintic joint trajectory. Immutable after construction; thread safe.
class QuinticTrajectory {
 public:
  /// Plans through `waypoints` (at least one; all of the same size as the limits).
  /// Throws InvalidArgument on empty input, mismatched sizes, non-finite values or
  /// non-positive limits.
  static QuinticTrajectory Plan(const std::vector<std::vector<double>>& waypoints,
                                const JointLimits& limits);

  /// Total duration in seconds (0 for a single waypoint).
  double duration() const { return total_; }
  std::size_t num_joints() const { return waypoints_.front().size(); }
  std::size_t num_segments() const { return durations_.size(); }

  /// Position / velocity / acceleration at time t (clamped to [0, duration()]).
  std::vector<double> Position(double t) const;
  std::vector<double> Velocity(double t) const;
  std::vector<double> Acceleration(double t) const;
  /// Phase s ∈ [0, 1] of the whole trajectory at time t (0 at start, 1 at the end), the
  /// quintic blend of the segment containing t mapped onto the segment index.
  double Phase(double t) const;

 private:
  std::vector<std::vector<double>> waypoints_;
  std::vector<double> durations_;
  double total_ = 0.0;

  // Segment index and local normalised time τ for t.
  void Locate(double t, std::size_t* segment, double* tau) const;
};

}  // namespace kaboum::drivers
