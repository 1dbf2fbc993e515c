// Internal to kaboum_geometry: the contraction-point QP of Algorithm 1 (quadrics, the
// problem min vᵀAv + 2bᵀv + c s.t. nᵢᵀv + dᵢ ≥ τ, the paper's enumeration and the dual
// active-set solver), split from bounding_mesh.cc so the solver and the simplification
// loop can be worked on separately. Everything is inline: the loop calls it ~600k times
// per igea run and must keep it inlined.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "kaboum/geometry/bounding_mesh.h"

namespace kaboum::geometry::contraction {

constexpr double kInf = std::numeric_limits<double>::infinity();

using Plane = ContractionPlane;

// Symmetric 4x4 quadric: f(v) = [v;1]^T Q [v;1], stored as its 10 distinct entries.
struct Quadric {
  double xx = 0, xy = 0, xz = 0, xw = 0, yy = 0, yz = 0, yw = 0, zz = 0, zw = 0, ww = 0;
  void AddPlane(const Eigen::Vector3d& n, double d) {
    xx += n.x() * n.x();
    xy += n.x() * n.y();
    xz += n.x() * n.z();
    xw += n.x() * d;
    yy += n.y() * n.y();
    yz += n.y() * n.z();
    yw += n.y() * d;
    zz += n.z() * n.z();
    zw += n.z() * d;
    ww += d * d;
  }
  Quadric& operator+=(const Quadric& o) {
    xx += o.xx;
    xy += o.xy;
    xz += o.xz;
    xw += o.xw;
    yy += o.yy;
    yz += o.yz;
    yw += o.yw;
    zz += o.zz;
    zw += o.zw;
    ww += o.ww;
    return *this;
  }
};

// f(v) = v^T A v + 2 b^T v + c.
struct Problem {
  Eigen::Matrix3d A;
  Eigen::Vector3d b;
  double c = 0;
  double Eval(const Eigen::Vector3d& v) const { return v.dot(A * v) + 2.0 * b.dot(v) + c; }
};

inline Problem MakeProblem(const Quadric& q1, const Quadric& q2, const Eigen::Vector3d& midpoint) {
  Quadric q = q1;
  q += q2;
  Problem p;
  p.A << q.xx, q.xy, q.xz, q.xy, q.yy, q.yz, q.xz, q.yz, q.zz;
  p.b << q.xw, q.yw, q.zw;
  p.c = q.ww;
  // A weak pull towards the edge midpoint makes flat and cylindrical regions (singular A)
  // well posed; it only raises costs, so stopping at ε² stays conservative.
  const double w = 1e-5 * std::max(q.xx + q.yy + q.zz, 1e-300);
  p.A.diagonal().array() += w;
  p.b -= w * midpoint;
  p.c += w * midpoint.squaredNorm();
  return p;
}

// ---------------------------------------------------------------------------------------
// Algorithm 1 as the paper states it (fallback and test oracle).

// Solves the KKT system of min f s.t. n_i·v + d_i = tau (i in S): up to 6 unknowns.
inline bool SolveEquality(const Problem& p, const Plane* const* active, int m, double tau,
                          Eigen::Vector3d* v, double* mu) {
  const int n = 3 + m;
  double M[6][7];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M[r][c] = 2.0 * p.A(r, c);
    for (int i = 0; i < m; ++i) M[r][3 + i] = -active[i]->n[r];
    M[r][n] = -2.0 * p.b[r];
  }
  for (int i = 0; i < m; ++i) {
    for (int c = 0; c < 3; ++c) M[3 + i][c] = active[i]->n[c];
    for (int j = 0; j < m; ++j) M[3 + i][3 + j] = 0.0;
    M[3 + i][n] = tau - active[i]->d;
  }
  const double scale = 2.0 * p.A.cwiseAbs().maxCoeff() + 1.0;
  for (int col = 0; col < n; ++col) {
    int piv = col;
    for (int r = col + 1; r < n; ++r) {
      if (std::abs(M[r][col]) > std::abs(M[piv][col])) piv = r;
    }
    if (std::abs(M[piv][col]) < 1e-12 * scale) return false;
    if (piv != col) {
      for (int c = 0; c <= n; ++c) std::swap(M[piv][c], M[col][c]);
    }
    for (int r = col + 1; r < n; ++r) {
      const double f = M[r][col] / M[col][col];
      if (f == 0.0) continue;
      for (int c = col; c <= n; ++c) M[r][c] -= f * M[col][c];
    }
  }
  double x[6];
  for (int r = n - 1; r >= 0; --r) {
    double s = M[r][n];
    for (int c = r + 1; c < n; ++c) s -= M[r][c] * x[c];
    x[r] = s / M[r][r];
  }
  *v = Eigen::Vector3d(x[0], x[1], x[2]);
  for (int i = 0; i < m; ++i) mu[i] = x[3 + i];
  return v->allFinite();
}

// Enumerate 0/1/2/3-subsets of active planes and keep the best feasible candidate; a
// feasible KKT point (multipliers ≥ 0) is the global optimum of this convex QP, so the
// search stops there. Planes with a non-finite offset impose nothing.
inline ContractionPoint Enumerate(const Problem& p, const Plane* planes, int k, double tau) {
  ContractionPoint best;
  best.enumerated = true;
  auto feasible = [&](const Eigen::Vector3d& v) {
    for (int i = 0; i < k; ++i) {
      if (planes[i].n.dot(v) + planes[i].d < 0.5 * tau) return false;
    }
    return true;
  };
  const Plane* active[3] = {nullptr, nullptr, nullptr};
  double mu[3];
  Eigen::Vector3d v;
  auto consider = [&](int m) {
    if (!SolveEquality(p, active, m, tau, &v, mu)) return false;
    if (!feasible(v)) return false;
    const double cost = p.Eval(v);
    if (cost < best.cost) {
      best.feasible = true;
      best.cost = cost;
      best.v = v;
    }
    const double mu_tol = -1e-9 * (1.0 + std::abs(cost));
    for (int i = 0; i < m; ++i) {
      if (mu[i] < mu_tol) return false;
    }
    return true;  // KKT point: optimal
  };
  if (consider(0)) return best;
  for (int i = 0; i < k; ++i) {
    active[0] = &planes[i];
    if (consider(1)) return best;
  }
  for (int i = 0; i < k; ++i) {
    for (int j = i + 1; j < k; ++j) {
      active[0] = &planes[i];
      active[1] = &planes[j];
      if (consider(2)) return best;
    }
  }
  for (int i = 0; i < k; ++i) {
    for (int j = i + 1; j < k; ++j) {
      for (int l = j + 1; l < k; ++l) {
        active[0] = &planes[i];
        active[1] = &planes[j];
        active[2] = &planes[l];
        if (consider(3)) return best;
      }
    }
  }
  return best;
}

// ---------------------------------------------------------------------------------------
// Dual active-set solver (Goldfarb–Idnani 1983 specialised to 3 unknowns).
//
// With A = L Lᵀ and v = v0 + L⁻ᵀu (v0 the unconstrained minimum), f(v) = f(v0) + |u|² and
// plane i reads gᵢᵀu ≥ sᵢ with gᵢ = L⁻¹nᵢ, sᵢ = τ − dᵢ − nᵢᵀv0: the problem is the
// projection of the origin onto a polyhedron. The walk keeps u = Σ λⱼgⱼ with λ ≥ 0 (dual
// feasible) and adds the most violated plane with a full or partial step (the partial
// step drops the active plane whose multiplier reaches 0); it ends at a primal feasible
// point, which is then the unique optimum.

// Cholesky factor of a symmetric 3x3 matrix (lower triangle, inverse diagonal).
struct Cholesky3 {
  double l10 = 0, l20 = 0, l21 = 0, i00 = 0, i11 = 0, i22 = 0;
  bool Factor(const Eigen::Matrix3d& A) {
    const double d0 = A(0, 0);
    if (!(d0 > 0.0)) return false;
    const double l00 = std::sqrt(d0);
    i00 = 1.0 / l00;
    l10 = A(1, 0) * i00;
    l20 = A(2, 0) * i00;
    const double d1 = A(1, 1) - l10 * l10;
    if (!(d1 > 1e-14 * A(1, 1))) return false;
    i11 = 1.0 / std::sqrt(d1);
    l21 = (A(2, 1) - l20 * l10) * i11;
    const double d2 = A(2, 2) - l20 * l20 - l21 * l21;
    if (!(d2 > 1e-14 * A(2, 2))) return false;
    i22 = 1.0 / std::sqrt(d2);
    return std::isfinite(i00 + i11 + i22 + l10 + l20 + l21);
  }
  // L⁻¹ x
  Eigen::Vector3d Forward(const Eigen::Vector3d& x) const {
    const double y0 = x.x() * i00;
    const double y1 = (x.y() - l10 * y0) * i11;
    const double y2 = (x.z() - l20 * y0 - l21 * y1) * i22;
    return {y0, y1, y2};
  }
  // L⁻ᵀ y
  Eigen::Vector3d Backward(const Eigen::Vector3d& y) const {
    const double x2 = y.z() * i22;
    const double x1 = (y.y() - l21 * x2) * i11;
    const double x0 = (y.x() - l10 * x1 - l20 * x2) * i00;
    return {x0, x1, x2};
  }
};

enum class WalkResult { kOptimal, kGaveUp, kAbove };

inline constexpr int kMaxWalkSteps = 40;

// Stops with kAbove (and |u|² in *u2_out) once |u|² exceeds `stop_u2`: the dual walk's
// objective only grows (Goldfarb–Idnani), so the optimum's |u|² is above it too. The
// simplifier stops at ε² and refuses the edge (refusing is always safe: only compression
// could suffer if rounding broke the monotonicity).
inline WalkResult DualActiveSet(const Cholesky3& L, const Eigen::Vector3d& v0, const Plane* planes,
                                int k, double tau, Eigen::Vector3d* v_out, double stop_u2 = kInf,
                                double* u2_out = nullptr) {
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = v0;
  int active[3];
  Eigen::Vector3d g[3];
  double lambda[3];
  int m = 0;
  int steps = 0;
  const double accept = 0.5 * tau;
  for (;;) {
    int p = -1;
    double worst = accept;
    for (int i = 0; i < k; ++i) {
      const double value = planes[i].n.dot(v) + planes[i].d;
      if (value < worst) {
        worst = value;
        p = i;
      }
    }
    if (p < 0) {
      *v_out = v;
      return WalkResult::kOptimal;
    }
    for (int j = 0; j < m; ++j) {
      if (active[j] == p) return WalkResult::kGaveUp;  // rounding: an active plane violated
    }
    const Eigen::Vector3d gp = L.Forward(planes[p].n);
    const double sp = tau - planes[p].d - planes[p].n.dot(v0);
    const double gp2 = gp.squaredNorm();
    double lambda_p = 0.0;
    for (;;) {
      if (++steps > kMaxWalkSteps) return WalkResult::kGaveUp;
      // r = (NᵀN)⁻¹Nᵀgp (how the active multipliers trade against the new one) and
      // z = gp − N r (the primal step direction, orthogonal to the active normals).
      double r[3] = {0.0, 0.0, 0.0};
      Eigen::Vector3d z = gp;
      if (m == 1) {
        r[0] = g[0].dot(gp) / g[0].squaredNorm();
        z -= r[0] * g[0];
      } else if (m == 2) {
        const double a00 = g[0].squaredNorm();
        const double a01 = g[0].dot(g[1]);
        const double a11 = g[1].squaredNorm();
        const double det = a00 * a11 - a01 * a01;
        if (!(det > 1e-14 * a00 * a11)) return WalkResult::kGaveUp;
        const double q0 = g[0].dot(gp);
        const double q1 = g[1].dot(gp);
        r[0] = (a11 * q0 - a01 * q1) / det;
        r[1] = (a00 * q1 - a01 * q0) / det;
        z -= r[0] * g[0] + r[1] * g[1];
      } else if (m == 3) {
        const Eigen::Vector3d c12 = g[1].cross(g[2]);
        const double det = g[0].dot(c12);
        if (!(std::abs(det) > 1e-7 * g[0].norm() * c12.norm())) return WalkResult::kGaveUp;
        r[0] = gp.dot(c12) / det;
        r[1] = g[0].dot(gp.cross(g[2])) / det;
        r[2] = g[0].dot(g[1].cross(gp)) / det;
        z.setZero();
      }
      const double zz = z.squaredNorm();
      const double violation = sp - gp.dot(u);
      const bool full_possible = zz > 1e-14 * gp2;
      const double t2 = full_possible ? violation / zz : kInf;
      double t1 = kInf;
      int drop = -1;
      for (int j = 0; j < m; ++j) {
        if (r[j] > 0.0) {
          const double t = lambda[j] / r[j];
          if (t < t1) {
            t1 = t;
            drop = j;
          }
        }
      }
      // No dual step either: the planes admit no point (or are numerically dependent);
      // the enumeration decides.
      if (drop < 0 && !full_possible) return WalkResult::kGaveUp;
      const double t = std::min(t1, t2);
      if (full_possible) u += t * z;
      for (int j = 0; j < m; ++j) lambda[j] -= t * r[j];
      lambda_p += t;
      if (full_possible && t2 <= t1) {
        active[m] = p;
        g[m] = gp;
        lambda[m] = lambda_p;
        ++m;
        break;
      }
      // Partial step: plane `drop` leaves the active set, p stays pending.
      --m;
      active[drop] = active[m];
      g[drop] = g[m];
      lambda[drop] = lambda[m];
    }
    if (const double u2 = u.squaredNorm(); u2 > stop_u2) {
      *u2_out = u2;
      return WalkResult::kAbove;
    }
    v = v0 + L.Backward(u);
    if (!v.allFinite()) return WalkResult::kGaveUp;
  }
}

// With a finite `stop`, may return early with feasible = false and `cost` a lower bound of
// the optimum above `stop` (the walk's cost only grows).
inline ContractionPoint Optimise(const Problem& p, const Plane* planes, int k, double tau,
                                 double stop = kInf) {
  Cholesky3 L;
  if (L.Factor(p.A)) {
    const Eigen::Vector3d v0 = -L.Backward(L.Forward(p.b));
    const double f0 = p.c + p.b.dot(v0);
    Eigen::Vector3d v;
    double u2 = 0.0;
    switch (DualActiveSet(L, v0, planes, k, tau, &v, stop - f0, &u2)) {
      case WalkResult::kAbove: {
        ContractionPoint c;
        c.cost = f0 + u2;
        return c;
      }
      case WalkResult::kOptimal: {
        ContractionPoint c;
        c.feasible = true;
        c.v = v;
        c.cost = p.Eval(v);
        return c;
      }
      case WalkResult::kGaveUp:
        break;
    }
  }
  return Enumerate(p, planes, k, tau);
}

// Lower bound of the constrained optimum: the unconstrained quadric minimum. It ignores the
// planes, so it stays a lower bound when a neighbour's contraction changes the star
// (only a change of an endpoint's quadric, which re-pushes the edge, invalidates it).
// A key that also counts the star planes (the worst single violated plane) is tighter and
// saves evaluations, but the contraction order it gives leaves coarser bounding meshes that
// decompose into more convex pieces, so the plain quadric minimum is the key.
inline double QuadricMinimum(const Problem& p) {
  Cholesky3 L;
  if (!L.Factor(p.A)) return 0.0;
  const Eigen::Vector3d v0 = -L.Backward(L.Forward(p.b));
  const double value = p.c + p.b.dot(v0);
  return std::isfinite(value) ? std::max(value, 0.0) : 0.0;
}

}  // namespace kaboum::geometry::contraction
