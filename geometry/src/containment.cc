#include "kaboum/geometry/containment.h"

#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "kaboum/geometry/convex_hull.h"

namespace kaboum::geometry {

double TriangleSolidAngle(const Eigen::Vector3d& pa, const Eigen::Vector3d& pb,
                          const Eigen::Vector3d& pc, const Eigen::Vector3d& point) {
  const Eigen::Vector3d a = pa - point;
  const Eigen::Vector3d b = pb - point;
  const Eigen::Vector3d c = pc - point;
  const double la = a.norm();
  const double lb = b.norm();
  const double lc = c.norm();
  const double num = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return 2.0 * std::atan2(num, den);
}

double WindingNumber(const TriangleMesh& mesh, const Eigen::Vector3d& point) {
  double total = 0.0;
  for (const auto& t : mesh.triangles) {
    total += TriangleSolidAngle(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]],
                                point);
  }
  return total / (4.0 * M_PI);
}

bool InsideMesh(const TriangleMesh& mesh, const Eigen::Vector3d& point) {
  return WindingNumber(mesh, point) >= 0.5;
}

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) return a;  // degenerate triangle
  const double v = vb / denom;
  const double w = vc / denom;
  return a + ab * v + ac * w;
}

double DistanceToMeshBruteForce(const TriangleMesh& mesh, const Eigen::Vector3d& point) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d q = ClosestPointOnTriangle(point, mesh.vertices[t[0]],
                                                     mesh.vertices[t[1]], mesh.vertices[t[2]]);
    best = std::min(best, (q - point).squaredNorm());
  }
  return std::sqrt(best);
}

bool InsideConvexSet(const ConvexSet& pieces, const Eigen::Vector3d& point, double tolerance) {
  for (const auto& piece : pieces) {
    if (ConvexContains(piece, point, tolerance)) return true;
  }
  return false;
}

}  // namespace kaboum::geometry
