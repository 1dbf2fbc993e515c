#include "kaboum/geometry/mesh_winding.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "kaboum/common/error.h"
#include "kaboum/geometry/containment.h"
#include "mesh_internal.h"

namespace kaboum::geometry {

FastWindingNumber::FastWindingNumber(TriangleMesh mesh, double beta)
    : mesh_(std::move(mesh)), beta_(beta) {
  if (!(beta >= 1.0)) {
    throw InvalidArgument("FastWindingNumber: beta = " + std::to_string(beta) +
                          ", expected >= 1");
  }
  for (std::size_t t = 0; t < mesh_.triangles.size(); ++t) {
    for (auto idx : mesh_.triangles[t]) {
      if (idx >= mesh_.vertices.size()) {
        throw InvalidArgument("FastWindingNumber: triangle " + std::to_string(t) +
                              " references vertex " + std::to_string(idx) + ", expected < " +
                              std::to_string(mesh_.vertices.size()));
      }
    }
  }
  const auto n = static_cast<std::uint32_t>(mesh_.triangles.size());
  order_.resize(n);
  centroids_.resize(n);
  dipoles_.resize(n);
  radius2_.resize(n);
  for (std::uint32_t t = 0; t < n; ++t) {
    order_[t] = t;
    const auto& tri = mesh_.triangles[t];
    const Eigen::Vector3d& a = mesh_.vertices[tri[0]];
    const Eigen::Vector3d& b = mesh_.vertices[tri[1]];
    const Eigen::Vector3d& c = mesh_.vertices[tri[2]];
    centroids_[t] = (a + b + c) / 3.0;
    dipoles_[t] = 0.5 * (b - a).cross(c - a);
    radius2_[t] = std::max({(a - centroids_[t]).squaredNorm(), (b - centroids_[t]).squaredNorm(),
                            (c - centroids_[t]).squaredNorm()});
  }
  nodes_.reserve(n / 2 + 2);
  if (n > 0) Build(0, n);
  // 2-cycle test: per undirected edge, forward minus backward uses must vanish.
  std::vector<std::pair<std::uint64_t, int>> edges;
  edges.reserve(3 * static_cast<std::size_t>(n));
  for (const auto& tri : mesh_.triangles) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = tri[k];
      const std::uint32_t b = tri[(k + 1) % 3];
      edges.emplace_back(a < b ? (std::uint64_t{a} << 32 | b) : (std::uint64_t{b} << 32 | a),
                         a < b ? 1 : -1);
    }
  }
  std::sort(edges.begin(), edges.end());
  closed_ = n > 0;
  for (std::size_t k = 0; k < edges.size() && closed_;) {
    std::size_t j = k;
    int sum = 0;
    while (j < edges.size() && edges[j].first == edges[k].first) sum += edges[j++].second;
    closed_ = sum == 0;
    k = j;
  }
  if (!mesh_.vertices.empty()) {
    Eigen::Vector3d lo;
    Eigen::Vector3d hi;
    internal::Bounds(mesh_.vertices, &lo, &hi);
    diagonal_ = (hi - lo).norm();
  }
}

bool FastWindingNumber::RayCrossings(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                     std::uint32_t skip, int* count) const {
  constexpr double kBary = 1e-7;  // relative margin to edges and vertices
  const double min_s = 1e-9 * diagonal_;
  const Eigen::Vector3d inv_dir = dir.cwiseInverse();
  *count = 0;
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    // Slab test: does the ray (s > 0) meet the node's box, padded by min_s?
    double s_near = 0.0;
    double s_far = std::numeric_limits<double>::infinity();
    bool miss = false;
    for (int axis = 0; axis < 3 && !miss; ++axis) {
      const double lo = node.lo[axis] - min_s - origin[axis];
      const double hi = node.hi[axis] + min_s - origin[axis];
      if (dir[axis] == 0.0) {
        miss = lo > 0.0 || hi < 0.0;
        continue;
      }
      double a = lo * inv_dir[axis];
      double b = hi * inv_dir[axis];
      if (a > b) std::swap(a, b);
      s_near = std::max(s_near, a);
      s_far = std::min(s_far, b);
      miss = s_near > s_far;
    }
    if (miss) continue;
    if (node.count == 0) {
      stack[top++] = node.left;
      stack[top++] = node.right;
      continue;
    }
    for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
      const std::uint32_t t = order_[k];
      if (t == skip) continue;
      const auto& tri = mesh_.triangles[t];
      const Eigen::Vector3d& a = mesh_.vertices[tri[0]];
      const Eigen::Vector3d e1 = mesh_.vertices[tri[1]] - a;
      const Eigen::Vector3d e2 = mesh_.vertices[tri[2]] - a;
      // Möller–Trumbore.
      const Eigen::Vector3d pvec = dir.cross(e2);
      const double det = e1.dot(pvec);
      const Eigen::Vector3d tvec = origin - a;
      const Eigen::Vector3d normal = e1.cross(e2);
      const double nlen = normal.norm();
      if (!(nlen > 0.0)) continue;  // degenerate: no area, no crossing
      if (std::abs(det) <= 1e-9 * nlen) {
        // Parallel: a crossing only if the ray lies in the triangle's plane.
        if (std::abs(normal.dot(tvec)) <= min_s * nlen) return false;
        continue;
      }
      const double inv = 1.0 / det;
      const double u = tvec.dot(pvec) * inv;
      if (u < -kBary || u > 1.0 + kBary) continue;
      const Eigen::Vector3d qvec = tvec.cross(e1);
      const double v = dir.dot(qvec) * inv;
      if (v < -kBary || u + v > 1.0 + kBary) continue;
      const double s = e2.dot(qvec) * inv;
      if (s < -min_s) continue;
      if (s <= min_s) return false;  // starts on (or next to) another triangle
      if (u < kBary || v < kBary || u + v > 1.0 - kBary) return false;  // grazes an edge
      // Leaving through the outer side (normal along the ray) raises w behind the origin.
      *count += det < 0.0 ? 1 : -1;
    }
  }
  return true;
}

std::uint32_t FastWindingNumber::Build(std::uint32_t first, std::uint32_t count) {
  const auto id = static_cast<std::uint32_t>(nodes_.size());
  nodes_.push_back(Node{});
  Eigen::Vector3d dipole = Eigen::Vector3d::Zero();
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  double area = 0.0;
  for (std::uint32_t k = first; k < first + count; ++k) {
    const std::uint32_t t = order_[k];
    const Eigen::Vector3d& n = dipoles_[t];
    dipole += n;
    const double ta = n.norm();
    area += ta;
    weighted += ta * centroids_[t];
    lo = lo.cwiseMin(centroids_[t]);
    hi = hi.cwiseMax(centroids_[t]);
  }
  const Eigen::Vector3d centre = area > 0.0 ? Eigen::Vector3d(weighted / area) : 0.5 * (lo + hi);
  double radius = 0.0;
  Eigen::Vector3d vlo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d vhi = -vlo;
  for (std::uint32_t k = first; k < first + count; ++k) {
    for (auto v : mesh_.triangles[order_[k]]) {
      radius = std::max(radius, (mesh_.vertices[v] - centre).norm());
      vlo = vlo.cwiseMin(mesh_.vertices[v]);
      vhi = vhi.cwiseMax(mesh_.vertices[v]);
    }
  }
  Node node{centre, dipole, radius, vlo, vhi, first, count, 0, 0};
  if (count > 8) {
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const std::uint32_t half = count / 2;
    std::nth_element(order_.begin() + first, order_.begin() + first + half,
                     order_.begin() + first + count, [&](std::uint32_t x, std::uint32_t y) {
                       return centroids_[x][axis] < centroids_[y][axis];
                     });
    node.count = 0;
    node.left = Build(first, half);
    node.right = Build(first + half, count - half);
  }
  nodes_[id] = node;
  return id;
}

double FastWindingNumber::Evaluate(const Eigen::Vector3d& point, std::uint32_t skip) const {
  if (nodes_.empty()) return 0.0;
  double total = 0.0;
  const double beta2 = beta_ * beta_;
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    const Eigen::Vector3d r = node.centre - point;
    const double d = r.norm();
    if (d > beta_ * node.radius) {
      // A far cluster seen from `point`: the dipole term of its solid angle.
      total += node.dipole.dot(r) / (d * d * d);
      continue;
    }
    if (node.count > 0) {
      for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
        const std::uint32_t t = order_[k];
        if (t == skip) continue;
        const Eigen::Vector3d rt = centroids_[t] - point;
        const double dt2 = rt.squaredNorm();
        if (dt2 > beta2 * radius2_[t]) {
          // A far triangle: its own dipole term (same accuracy rule as clusters).
          total += dipoles_[t].dot(rt) / (dt2 * std::sqrt(dt2));
          continue;
        }
        const auto& tri = mesh_.triangles[t];
        total += TriangleSolidAngle(mesh_.vertices[tri[0]], mesh_.vertices[tri[1]],
                                    mesh_.vertices[tri[2]], point);
      }
      continue;
    }
    stack[top++] = node.left;
    stack[top++] = node.right;
  }
  return total / (4.0 * M_PI);
}

std::vector<double> FastWindingNumber::BackSideWindingNumbers() const {
  std::vector<double> back(mesh_.triangles.size(), std::numeric_limits<double>::infinity());
  for (std::uint32_t t = 0; t < mesh_.triangles.size(); ++t) {
    const auto& tri = mesh_.triangles[t];
    const Eigen::Vector3d& a = mesh_.vertices[tri[0]];
    const Eigen::Vector3d n = (mesh_.vertices[tri[1]] - a).cross(mesh_.vertices[tri[2]] - a);
    if (!(n.squaredNorm() > 0.0)) continue;
    if (closed_) {
      // Exact integer: signed crossings of a ray leaving the back side, in up to four
      // directions (fixed pseudo-random tilts) before falling back to the approximation.
      const Eigen::Vector3d back_dir = -n.normalized();
      bool counted = false;
      for (int attempt = 0; attempt < 4 && !counted; ++attempt) {
        Eigen::Vector3d dir = back_dir;
        if (attempt > 0) {
          const double phase = 2.399963 * attempt + 0.7 * t;
          Eigen::Vector3d tilt(std::cos(phase), std::sin(phase), std::cos(1.7 * phase));
          tilt -= tilt.dot(back_dir) * back_dir;
          if (tilt.squaredNorm() > 1e-12) dir = (back_dir + 0.5 * tilt.normalized()).normalized();
        }
        int crossings = 0;
        if (RayCrossings(centroids_[t], dir, t, &crossings)) {
          back[t] = crossings;
          counted = true;
        }
      }
      if (counted) continue;
    }
    back[t] = Evaluate(centroids_[t], t) + 0.5;
  }
  return back;
}

}  // namespace kaboum::geometry
