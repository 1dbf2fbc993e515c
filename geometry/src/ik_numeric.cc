#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <Eigen/Dense>

#include "kaboum/common/error.h"
#include "kaboum/geometry/ik.h"
#include "kaboum/geometry/kinematics.h"

namespace kaboum::geometry {
namespace {

struct Error6 {
  Eigen::Matrix<double, 6, 1> e;
  double pos, rot;
};

Error6 Measure(const Pose& target, const Pose& X, bool position_only) {
  Error6 r;
  r.e = PoseError(target, X);
  r.pos = r.e.head<3>().norm();
  r.rot = r.e.tail<3>().norm();
  if (position_only) {
    r.e.tail<3>().setZero();
    r.rot = 0;
  }
  return r;
}

}  // namespace

IkResult SolveIk(const RobotModel& model, const Pose& X_BT, const Eigen::VectorXd& seed,
                 const IkOptions& options) {
  if (seed.size() != model.num_dofs())
    throw InvalidArgument("SolveIk: seed has " + std::to_string(seed.size()) + " entries, expected " +
                          std::to_string(model.num_dofs()));
  if (!(options.position_tolerance > 0) || !(options.orientation_tolerance > 0))
    throw InvalidArgument("SolveIk: tolerances must be > 0");
  const std::vector<int>& chain = model.tool_chain_dofs();
  const int n = static_cast<int>(chain.size());
  const Eigen::VectorXd lo = model.lower_limits(), hi = model.upper_limits();
  const Eigen::VectorXd slo = model.SamplingLower(), shi = model.SamplingUpper();
  std::mt19937 rng(options.seed);
  auto clamp = [&](Eigen::VectorXd q) { return q.cwiseMax(lo).cwiseMin(hi); };

  IkResult best;
  best.q = clamp(seed);
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::VectorXd q = best.q;
  const double rot_weight = options.position_only ? 0.0 : 1.0;
  for (int attempt = 0; attempt <= options.max_restarts; ++attempt) {
    if (attempt > 0) {
      for (int d : chain) q[d] = std::uniform_real_distribution<double>(slo[d], shi[d])(rng);
    }
    ++best.attempts;
    Pose X;
    Eigen::MatrixXd J = ComputeToolJacobian(model, q, &X);
    Error6 err = Measure(X_BT, X, options.position_only);
    double lambda = options.damping;
    for (int it = 0; it < options.max_iterations; ++it) {
      ++best.iterations;
      const double cost = err.pos * err.pos + rot_weight * err.rot * err.rot;
      if (cost < best_cost) {
        best_cost = cost;
        best.q = q;
        best.position_error = err.pos;
        best.orientation_error = err.rot;
      }
      if (err.pos <= options.position_tolerance && err.rot <= options.orientation_tolerance) {
        best.success = true;
        return best;
      }
      Eigen::MatrixXd Jc(6, n);
      for (int k = 0; k < n; ++k) Jc.col(k) = J.col(chain[k]);
      if (options.position_only) Jc.bottomRows<3>().setZero();
      // Levenberg–Marquardt: try steps with growing damping until the error drops.
      bool improved = false;
      for (int tries = 0; tries < 8 && !improved; ++tries) {
        // Active set: a joint at a limit that the step would push further out is locked
        // (its column dropped) and the step re-solved, so the other joints take over; a
        // clamped step would otherwise stall at the limit (e.g. a mobile base at its bound).
        Eigen::MatrixXd Jl = Jc;
        Eigen::VectorXd dq;
        for (int pass = 0; pass <= n; ++pass) {
          const Eigen::MatrixXd A = Jl * Jl.transpose() + lambda * lambda * Eigen::MatrixXd::Identity(6, 6);
          dq = Jl.transpose() * A.ldlt().solve(err.e);
          bool locked = false;
          for (int k = 0; k < n; ++k) {
            const int d = chain[k];
            if (Jl.col(k).isZero() || !((q[d] <= lo[d] && dq[k] < 0) || (q[d] >= hi[d] && dq[k] > 0))) continue;
            Jl.col(k).setZero();
            locked = true;
          }
          if (!locked) break;
        }
        const double norm = dq.cwiseAbs().maxCoeff();
        if (norm > options.max_step) dq *= options.max_step / norm;
        Eigen::VectorXd trial = q;
        for (int k = 0; k < n; ++k) trial[chain[k]] += dq[k];
        trial = clamp(trial);
        Pose Xt;
        Eigen::MatrixXd Jt = ComputeToolJacobian(model, trial, &Xt);
        const Error6 et = Measure(X_BT, Xt, options.position_only);
        if (et.pos * et.pos + rot_weight * et.rot * et.rot < cost) {
          q = trial;
          J = std::move(Jt);
          err = et;
          lambda = std::max(lambda * 0.3, 1e-9);
          improved = true;
        } else {
          lambda *= 10;
        }
      }
      if (!improved) break;  // local minimum (often a joint limit): restart
    }
    const double cost = err.pos * err.pos + rot_weight * err.rot * err.rot;
    if (cost < best_cost) {
      best_cost = cost;
      best.q = q;
      best.position_error = err.pos;
      best.orientation_error = err.rot;
    }
    if (err.pos <= options.position_tolerance && err.rot <= options.orientation_tolerance) {
      best.success = true;
      return best;
    }
  }
  return best;
}

bool IsReachable(const RobotModel& model, const Pose& X_BT, const IkOptions& options) {
  return SolveIk(model, X_BT, Eigen::VectorXd::Zero(model.num_dofs()), options).success;
}

}  // namespace kaboum::geometry
