#include "kaboum/geometry/ik_ur.h"

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "kaboum/common/error.h"
#include "kaboum/geometry/kinematics.h"

namespace kaboum::geometry {
namespace {

constexpr double kPi = std::numbers::pi;

// One DH transform Rz(θ) Tz(d) Tx(a) Rx(α), with cos α / sin α given exactly (UR twists
// are 0 and ±π/2, whose cosines must be exactly 0 for 1e-9 agreement).
Pose Dh(double theta, double d, double a, double ca, double sa) {
  Pose X;
  const double ct = std::cos(theta), st = std::sin(theta);
  X.linear() << ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0, sa, ca;
  X.translation() << a * ct, a * st, d;
  X.makeAffine();
  return X;
}
Pose Dh1(double t, const UrParameters& p) { return Dh(t, p.d1, 0, 0, 1); }
Pose Dh2(double t, const UrParameters& p) { return Dh(t, 0, p.a2, 1, 0); }
Pose Dh3(double t, const UrParameters& p) { return Dh(t, 0, p.a3, 1, 0); }
Pose Dh4(double t, const UrParameters& p) { return Dh(t, p.d4, 0, 0, 1); }
Pose Dh5(double t, const UrParameters& p) { return Dh(t, p.d5, 0, 0, -1); }
Pose Dh6(double t, const UrParameters& p) { return Dh(t, p.d6, 0, 1, 0); }

double Wrap(double x) {
  x = std::remainder(x, 2 * kPi);
  return x;
}

// Pose of the link `name` in the root frame at configuration q.
Pose LinkPose(const RobotModel& model, int link, const Eigen::VectorXd& q) {
  std::vector<Pose> X;
  ComputeLinkPoses(model, Pose::Identity(), q, &X);
  return X[link];
}

}  // namespace

Pose UrForwardKinematics(const UrParameters& p, const Eigen::Matrix<double, 6, 1>& t) {
  return Dh1(t[0], p) * Dh2(t[1], p) * Dh3(t[2], p) * Dh4(t[3], p) * Dh5(t[4], p) * Dh6(t[5], p);
}

UrIkSolver::UrIkSolver(const RobotModel& model, const UrParameters& parameters,
                       const std::string& dh_base_link, const std::string& flange_link)
    : model_(&model), p_(parameters), chain_(model.tool_chain_dofs()) {
  const int base = model.FindLink(dh_base_link), flange = model.FindLink(flange_link);
  if (base < 0) throw InvalidArgument("UrIkSolver: robot '" + model.name() + "' has no link '" + dh_base_link + "'");
  if (flange < 0) throw InvalidArgument("UrIkSolver: robot '" + model.name() + "' has no link '" + flange_link + "'");
  if (chain_.size() != 6)
    throw InvalidArgument("UrIkSolver: robot '" + model.name() + "' tool chain has " +
                          std::to_string(chain_.size()) + " dofs, expected 6");
  if (model.dofs_moving(base).size() != 0)
    throw InvalidArgument("UrIkSolver: DH base link '" + dh_base_link + "' is not fixed to the root");
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.num_dofs());
  X_RD_ = LinkPose(model, base, zero);
  X_FT_ = LinkPose(model, flange, zero).inverse() * LinkPose(model, model.tool_link(), zero);
  X_DR_ = X_RD_.inverse(Eigen::Isometry);
  X_TF_ = X_FT_.inverse(Eigen::Isometry);
  // Check the DH parameters against the model's own FK.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int trial = 0; trial < 8; ++trial) {
    Eigen::VectorXd q = zero;
    Eigen::Matrix<double, 6, 1> theta;
    for (int k = 0; k < 6; ++k) q[chain_[k]] = theta[k] = u(rng);
    const Pose expected = X_RD_ * UrForwardKinematics(p_, theta) * X_FT_;
    const PoseDistance d = MeasurePoseDistance(expected, ComputeToolPose(model, q));
    if (d.translation > 1e-9 || d.rotation > 1e-9)
      throw InvalidArgument("UrIkSolver: robot '" + model.name() +
                            "' does not match the UR DH parameters (FK differs by " +
                            std::to_string(d.translation) + " m / " + std::to_string(d.rotation) + " rad)");
  }
}

std::vector<Eigen::VectorXd> UrIkSolver::Solve(const Pose& X_BT) const {
  const UrParameters& p = p_;
  const Pose T = X_DR_ * X_BT * X_TF_;  // flange in DH base
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d p06 = T.translation();
  const Eigen::Vector3d p05 = p06 - p.d6 * R.col(2);
  std::vector<Eigen::VectorXd> out;
  out.reserve(8);
  const double rho = std::hypot(p05.x(), p05.y());
  if (rho < std::abs(p.d4) - 1e-12) return out;  // inside the shoulder-offset cylinder
  const double psi = std::atan2(p05.y(), p05.x());
  const double phi = std::acos(std::clamp(p.d4 / rho, -1.0, 1.0));
  const Pose T60 = T.inverse(Eigen::Isometry);
  for (double s1sign : {1.0, -1.0}) {
    const double t1 = psi + s1sign * phi + kPi / 2;
    const double c1 = std::cos(t1), s1 = std::sin(t1);
    const double c5 = (p06.x() * s1 - p06.y() * c1 - p.d4) / p.d6;
    if (std::abs(c5) > 1 + 1e-9) continue;
    for (double s5sign : {1.0, -1.0}) {
      const double t5 = s5sign * std::acos(std::clamp(c5, -1.0, 1.0));
      const double s5 = std::sin(t5);
      double t6 = 0;  // wrist singularity (s5 = 0): θ6 is free, take 0
      if (std::abs(s5) > 1e-12) {
        const Eigen::Vector3d X = T60.linear().col(0), Y = T60.linear().col(1);
        t6 = std::atan2((-X.y() * s1 + Y.y() * c1) / s5, (X.x() * s1 - Y.x() * c1) / s5);
      }
      // Frame 4 in frame 1: T14 = A1^-1 · T · A6^-1 · A5^-1.
      const Pose T14 = Dh1(t1, p).inverse(Eigen::Isometry) * T * Dh6(t6, p).inverse(Eigen::Isometry) *
                       Dh5(t5, p).inverse(Eigen::Isometry);
      const double x = T14.translation().x(), y = T14.translation().y();
      const double c3 = (x * x + y * y - p.a2 * p.a2 - p.a3 * p.a3) / (2 * p.a2 * p.a3);
      if (std::abs(c3) > 1 + 1e-9) continue;
      for (double s3sign : {1.0, -1.0}) {
        const double t3 = s3sign * std::acos(std::clamp(c3, -1.0, 1.0));
        const double t2 = std::atan2(y, x) - std::atan2(p.a3 * std::sin(t3), p.a2 + p.a3 * std::cos(t3));
        // R14 = Rz(θ2+θ3+θ4) · Rx(π/2): Rx leaves the first column alone.
        const double t234 = std::atan2(T14.linear()(1, 0), T14.linear()(0, 0));
        const double t4 = t234 - t2 - t3;
        Eigen::Matrix<double, 6, 1> theta;
        theta << Wrap(t1), Wrap(t2), Wrap(t3), Wrap(t4), Wrap(t5), Wrap(t6);
        // Verify by FK; drop numerically bad branches (near singularities).
        const Pose X = X_RD_ * UrForwardKinematics(p, theta) * X_FT_;
        // ‖ΔR‖_F = 2√2·sin(θ/2) ≥ θ for θ ≤ 1 rad, so ≤ 1e-9 bounds the angle by 1e-9 rad.
        if ((X.translation() - X_BT.translation()).norm() > 1e-9 ||
            (X.linear() - X_BT.linear()).norm() > 1e-9)
          continue;
        Eigen::VectorXd q = Eigen::VectorXd::Zero(model_->num_dofs());
        bool ok = true;
        for (int k = 0; k < 6 && ok; ++k) {
          const int dof = chain_[k];
          double v = theta[k];
          const double lo = model_->lower_limits()[dof], hi = model_->upper_limits()[dof];
          if (v < lo) v += 2 * kPi;
          if (v > hi) v -= 2 * kPi;
          ok = v >= lo && v <= hi;
          q[dof] = v;
        }
        if (!ok) continue;
        bool duplicate = false;
        for (const Eigen::VectorXd& other : out) duplicate = duplicate || (other - q).cwiseAbs().maxCoeff() < 1e-9;
        if (!duplicate) out.push_back(q);
      }
    }
  }
  return out;
}

}  // namespace kaboum::geometry
