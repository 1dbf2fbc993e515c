#include "kaboum/geometry/convex_offset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_hull.h"

namespace kaboum::geometry {
namespace {

// Unit-sphere points of a subdivided icosahedron.
std::vector<Eigen::Vector3d> SpherePoints(int level) {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> points = {
      {-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0}, {0, -1, phi}, {0, 1, phi},
      {0, -1, -phi}, {0, 1, -phi}, {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  std::vector<std::array<int, 3>> faces = {
      {0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
      {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& p : points) p.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      points.push_back((points[a] + points[b]).normalized());
      const int id = static_cast<int>(points.size()) - 1;
      midpoint.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& f : faces) {
      const int ab = mid(f[0], f[1]);
      const int bc = mid(f[1], f[2]);
      const int ca = mid(f[2], f[0]);
      next.push_back({f[0], ab, ca});
      next.push_back({f[1], bc, ab});
      next.push_back({f[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    faces = std::move(next);
  }
  return points;
}

struct Circumscriber {
  std::vector<Eigen::Vector3d> points;  // vertices of Q (inradius exactly >= 1)
  double overshoot = 1.0;
};

Circumscriber MakeCircumscriber(int level) {
  Circumscriber c;
  c.points = SpherePoints(level);
  const ConvexPolytope hull = ComputeConvexHull(c.points, ConvexHullOptions{0.0});
  double inradius = std::numeric_limits<double>::infinity();
  for (const auto& plane : hull.planes) inradius = std::min(inradius, -plane.w());
  // Scale so the inradius is at least 1 despite rounding.
  const double scale = (1.0 / inradius) * (1.0 + 1e-12);
  for (auto& p : c.points) p *= scale;
  c.overshoot = scale;
  return c;
}

const Circumscriber& CircumscriberFor(int level) {
  static const std::array<Circumscriber, 3> table = {MakeCircumscriber(0), MakeCircumscriber(1),
                                                     MakeCircumscriber(2)};
  return table[static_cast<std::size_t>(level)];
}

void CheckEpsilon(const char* who, double epsilon) {
  if (!(epsilon >= 0.0) || !std::isfinite(epsilon)) {
    throw InvalidArgument(std::string(who) + ": epsilon = " + std::to_string(epsilon) +
                          ", expected a finite value >= 0");
  }
}

}  // namespace

double EnlargementOvershoot(int sphere_level) {
  if (sphere_level < 0 || sphere_level > 2) {
    throw InvalidArgument("EnlargementOvershoot: sphere_level = " + std::to_string(sphere_level) +
                          ", expected 0, 1 or 2");
  }
  return CircumscriberFor(sphere_level).overshoot;
}

ConvexPolytope EnlargeConvex(const ConvexPolytope& polytope, double epsilon,
                             const EnlargeOptions& options) {
  CheckEpsilon("EnlargeConvex", epsilon);
  if (options.sphere_level < 0 || options.sphere_level > 2) {
    throw InvalidArgument("EnlargeConvex: sphere_level = " + std::to_string(options.sphere_level) +
                          ", expected 0, 1 or 2");
  }
  if (polytope.vertices.empty()) {
    throw InvalidArgument("EnlargeConvex: the polytope has no vertices, expected a non-empty one");
  }
  if (epsilon == 0.0) return ComputeConvexHull(polytope.vertices);
  const auto& q = CircumscriberFor(options.sphere_level).points;
  std::vector<Eigen::Vector3d> sums;
  sums.reserve(polytope.vertices.size() * q.size());
  for (const auto& v : polytope.vertices) {
    for (const auto& d : q) sums.push_back(v + epsilon * d);
  }
  return ComputeConvexHull(sums);
}

ConvexPolytope TrimConvex(const ConvexPolytope& polytope, double epsilon) {
  CheckEpsilon("TrimConvex", epsilon);
  if (polytope.vertices.empty() || polytope.planes.size() < 4) return {};
  Eigen::Vector3d lo = polytope.vertices.front();
  Eigen::Vector3d hi = lo;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& v : polytope.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
    centre += v;
  }
  centre /= static_cast<double>(polytope.vertices.size());
  const double diag = (hi - lo).norm();
  // depth(x) = min_i -(n_i·x + d_i) is concave; a subgradient ascent with a shrinking
  // step from the vertex centroid finds a point close to the deepest one.
  auto depth = [&](const Eigen::Vector3d& x, int* arg) {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < static_cast<int>(polytope.planes.size()); ++i) {
      const double s = -(polytope.planes[i].head<3>().dot(x) + polytope.planes[i].w());
      if (s < best) {
        best = s;
        *arg = i;
      }
    }
    return best;
  };
  Eigen::Vector3d x = centre;
  int arg = 0;
  double best_depth = depth(x, &arg);
  Eigen::Vector3d best_x = x;
  double step = 0.25 * diag;
  for (int iter = 0; iter < 400; ++iter) {
    x -= step * polytope.planes[arg].head<3>();
    const double d = depth(x, &arg);
    if (d > best_depth) {
      best_depth = d;
      best_x = x;
    } else {
      x = best_x;
      depth(x, &arg);
      step *= 0.7;
    }
  }
  const double margin = 1e-9 * diag;
  if (best_depth - epsilon <= margin) return {};
  // Dual points q_i = n_i / h_i with h_i the slack of the trimmed plane at best_x.
  std::vector<Eigen::Vector3d> dual;
  dual.reserve(polytope.planes.size());
  for (const auto& plane : polytope.planes) {
    const double h = -(plane.head<3>().dot(best_x) + plane.w() + epsilon);
    dual.push_back(plane.head<3>() / h);
  }
  const ConvexPolytope dual_hull = ComputeConvexHull(dual, ConvexHullOptions{0.0});
  std::vector<Eigen::Vector3d> primal;
  primal.reserve(dual_hull.planes.size());
  for (const auto& facet : dual_hull.planes) {
    // Facet a·y + b = 0 with b < 0 maps to the primal vertex a / (-b).
    if (!(facet.w() < 0.0)) continue;
    primal.push_back(best_x + facet.head<3>() / (-facet.w()));
  }
  if (primal.size() < 4) return {};
  try {
    return ComputeConvexHull(primal, ConvexHullOptions{0.0});
  } catch (const InvalidArgument&) {
    return {};  // flat erosion
  }
}

}  // namespace kaboum::geometry
