#include "kaboum/geometry/gjk.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ccd/ccd.h>

namespace kaboum::geometry {
namespace {

// Argmax of v·d over a vertex array; d already in the local frame.
inline int ArgMax(const Eigen::Vector3d* v, int n, const Eigen::Vector3d& d, double* best_out) {
  int best = 0;
  double best_dot = v[0].dot(d);
  for (int i = 1; i < n; ++i) {
    const double s = v[i].dot(d);
    if (s > best_dot) {
      best_dot = s;
      best = i;
    }
  }
  *best_out = best_dot;
  return best;
}

// The simplex: up to 4 points of the Minkowski difference A − B.
struct Simplex {
  Eigen::Vector3d p[4];
  int n = 0;
};

// Closest point to the origin on segment ab; reduces the simplex to the supporting subset.
Eigen::Vector3d ClosestSegment(Simplex* s, int ia, int ib) {
  const Eigen::Vector3d a = s->p[ia], b = s->p[ib];
  const Eigen::Vector3d ab = b - a;
  const double denom = ab.squaredNorm();
  const double t = denom > 0 ? -a.dot(ab) / denom : 0.0;
  if (t <= 0) {
    s->p[0] = a;
    s->n = 1;
    return a;
  }
  if (t >= 1) {
    s->p[0] = b;
    s->n = 1;
    return b;
  }
  s->p[0] = a;
  s->p[1] = b;
  s->n = 2;
  return a + t * ab;
}

// Closest point to the origin on triangle abc (Ericson, Real-Time Collision Detection
// §5.1.5, with p = origin), reducing the simplex to the feature that holds it.
Eigen::Vector3d ClosestTriangle(Simplex* s, int ia, int ib, int ic) {
  const Eigen::Vector3d a = s->p[ia], b = s->p[ib], c = s->p[ic];
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = -a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    s->p[0] = a;
    s->n = 1;
    return a;
  }
  const Eigen::Vector3d bp = -b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    s->p[0] = b;
    s->n = 1;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    s->p[0] = a;
    s->p[1] = b;
    s->n = 2;
    return a + v * ab;
  }
  const Eigen::Vector3d cp = -c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    s->p[0] = c;
    s->n = 1;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    s->p[0] = a;
    s->p[1] = c;
    s->n = 2;
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    s->p[0] = b;
    s->p[1] = c;
    s->n = 2;
    return b + w * (c - b);
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) {  // degenerate (collinear) triangle: fall back to its edges
    Simplex e1 = *s, e2 = *s, e3 = *s;
    const Eigen::Vector3d x1 = ClosestSegment(&e1, ia, ib);
    const Eigen::Vector3d x2 = ClosestSegment(&e2, ia, ic);
    const Eigen::Vector3d x3 = ClosestSegment(&e3, ib, ic);
    const double n1 = x1.squaredNorm(), n2 = x2.squaredNorm(), n3 = x3.squaredNorm();
    if (n1 <= n2 && n1 <= n3) {
      *s = e1;
      return x1;
    }
    if (n2 <= n3) {
      *s = e2;
      return x2;
    }
    *s = e3;
    return x3;
  }
  const double denom = 1.0 / sum;
  const double v = vb * denom, w = vc * denom;
  s->p[0] = a;
  s->p[1] = b;
  s->p[2] = c;
  s->n = 3;
  return a + ab * v + ac * w;
}

// Closest point on the tetrahedron; returns false (origin inside) with the simplex kept.
bool ClosestTetrahedron(Simplex* s, Eigen::Vector3d* v) {
  const Eigen::Vector3d& a = s->p[0];
  const Eigen::Vector3d& b = s->p[1];
  const Eigen::Vector3d& c = s->p[2];
  const Eigen::Vector3d& d = s->p[3];
  static constexpr int kFaces[4][4] = {{0, 1, 2, 3}, {0, 1, 3, 2}, {0, 2, 3, 1}, {1, 2, 3, 0}};
  const double volume = (b - a).dot((c - a).cross(d - a));
  const double scale = (b - a).squaredNorm() + (c - a).squaredNorm() + (d - a).squaredNorm();
  const bool degenerate = std::abs(volume) <= 1e-14 * std::pow(scale, 1.5);
  bool any_outside = false;
  double best = std::numeric_limits<double>::infinity();
  Simplex best_simplex;
  Eigen::Vector3d best_point = Eigen::Vector3d::Zero();
  for (const auto& f : kFaces) {
    const Eigen::Vector3d& p0 = s->p[f[0]];
    const Eigen::Vector3d n = (s->p[f[1]] - p0).cross(s->p[f[2]] - p0);
    const double side_origin = -n.dot(p0);
    const double side_opposite = n.dot(s->p[f[3]] - p0);
    // The origin is outside this face when it lies on the other side from the 4th point.
    const bool outside = degenerate || side_origin * side_opposite < 0 || side_opposite == 0;
    if (!outside) continue;
    any_outside = true;
    Simplex t = *s;
    const Eigen::Vector3d x = ClosestTriangle(&t, f[0], f[1], f[2]);
    const double nx = x.squaredNorm();
    if (nx < best) {
      best = nx;
      best_simplex = t;
      best_point = x;
    }
  }
  if (!any_outside) return false;
  *s = best_simplex;
  *v = best_point;
  return true;
}

template <bool kBoolean>
GjkResult Run(const ConvexShape& a, const ConvexShape& b, const GjkOptions& options) {
  const double margin = options.margin + a.margin + b.margin;
  GjkResult result;
  // Start from the difference of two actual points of A and B.
  Eigen::Vector3d v = (a.R0 * a.vertices[0] + a.t0) - (b.R0 * b.vertices[0] + b.t0);
  Simplex s;
  s.p[0] = v;
  s.n = 1;
  double lower = 0.0;
  double v2 = v.squaredNorm();
  const double tiny = 1e-24;
  for (int it = 0; it < options.max_iterations; ++it) {
    result.iterations = it + 1;
    if (v2 <= tiny) {  // origin on the simplex: overlap
      result.collide = true;
      result.distance_lower = result.distance_upper = 0.0;
      return result;
    }
    const Eigen::Vector3d w = Support(a, -v) - Support(b, v);
    const double vw = v.dot(w);
    const double vnorm = std::sqrt(v2);
    if (vw > 0) lower = std::max(lower, vw / vnorm);
    if (kBoolean && lower > margin) {
      result.collide = false;
      result.distance_lower = lower;
      result.distance_upper = vnorm;
      return result;
    }
    if (v2 - vw <= options.tolerance * v2) break;  // converged
    s.p[s.n++] = w;
    Eigen::Vector3d next;
    switch (s.n) {
      case 2: next = ClosestSegment(&s, 0, 1); break;
      case 3: next = ClosestTriangle(&s, 0, 1, 2); break;
      default:
        if (!ClosestTetrahedron(&s, &next)) {
          result.collide = true;
          result.distance_lower = result.distance_upper = 0.0;
          return result;
        }
        break;
    }
    const double next2 = next.squaredNorm();
    if (next2 >= v2) break;  // no progress: numerically converged
    v = next;
    v2 = next2;
    if (kBoolean && v2 <= margin * margin) {
      result.collide = true;
      result.distance_lower = lower;
      result.distance_upper = std::sqrt(v2);
      return result;
    }
  }
  result.distance_upper = std::sqrt(v2);
  result.distance_lower = std::min(lower, result.distance_upper);
  // Conservative: free only with a certified separation beyond the margin.
  result.collide = !(result.distance_lower > margin);
  return result;
}

}  // namespace

ConvexShape MakeShape(const ConvexPolytope& polytope, const Pose& X_WP, double margin) {
  ConvexShape s;
  s.vertices = polytope.vertices.data();
  s.num_vertices = static_cast<int>(polytope.vertices.size());
  s.R0 = X_WP.linear();
  s.t0 = X_WP.translation();
  s.margin = margin;
  return s;
}

ConvexShape MakeSweptShape(const ConvexPolytope& polytope, const Pose& X_W0, const Pose& X_W1,
                           double margin) {
  ConvexShape s = MakeShape(polytope, X_W0, margin);
  s.swept = true;
  s.R1 = X_W1.linear();
  s.t1 = X_W1.translation();
  return s;
}

Eigen::Vector3d Support(const ConvexShape& shape, const Eigen::Vector3d& d) {
  double best0 = 0;
  const Eigen::Vector3d d0 = shape.R0.transpose() * d;
  const int i0 = ArgMax(shape.vertices, shape.num_vertices, d0, &best0);
  const Eigen::Vector3d p0 = shape.R0 * shape.vertices[i0] + shape.t0;
  if (!shape.swept) return p0;
  double best1 = 0;
  const Eigen::Vector3d d1 = shape.R1.transpose() * d;
  const int i1 = ArgMax(shape.vertices, shape.num_vertices, d1, &best1);
  const Eigen::Vector3d p1 = shape.R1 * shape.vertices[i1] + shape.t1;
  return p0.dot(d) >= p1.dot(d) ? p0 : p1;
}

GjkResult GjkCollide(const ConvexShape& a, const ConvexShape& b, const GjkOptions& options) {
  return Run<true>(a, b, options);
}

namespace {
void CcdSupport(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* shape = static_cast<const ConvexShape*>(obj);
  const Eigen::Vector3d p = Support(*shape, Eigen::Vector3d(dir->v[0], dir->v[1], dir->v[2]));
  out->v[0] = p.x();
  out->v[1] = p.y();
  out->v[2] = p.z();
}
}  // namespace

bool LibccdCollide(const ConvexShape& a, const ConvexShape& b) {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = CcdSupport;
  ccd.support2 = CcdSupport;
  ccd.max_iterations = 500;
  return ccdGJKIntersect(&a, &b, &ccd) != 0;
}

GjkResult GjkDistance(const ConvexShape& a, const ConvexShape& b, const GjkOptions& options) {
  return Run<false>(a, b, options);
}

}  // namespace kaboum::geometry
