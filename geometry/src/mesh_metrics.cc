#include "kaboum/geometry/mesh_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Geometry>

#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/convex_hull.h"

namespace kaboum::geometry {
namespace {

double BoxDistanceSquared(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                          const Eigen::Vector3d& hi) {
  const Eigen::Vector3d d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  return d.squaredNorm();
}

std::vector<std::size_t> TestedVertices(const TriangleMesh& input, std::size_t max_vertices) {
  std::vector<char> used(input.vertices.size(), 0);
  for (const auto& t : input.triangles) {
    for (auto i : t) used[i] = 1;
  }
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (used[i]) ids.push_back(i);
  }
  if (max_vertices > 0 && ids.size() > max_vertices) {
    std::vector<std::size_t> strided;
    const double step = static_cast<double>(ids.size()) / static_cast<double>(max_vertices);
    for (std::size_t k = 0; k < max_vertices; ++k) {
      strided.push_back(ids[static_cast<std::size_t>(static_cast<double>(k) * step)]);
    }
    ids = std::move(strided);
  }
  return ids;
}

}  // namespace

double BoundingBoxDiagonal(const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return 0.0;
  Eigen::Vector3d lo = points.front();
  Eigen::Vector3d hi = lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

MeshDistanceQuery::MeshDistanceQuery(TriangleMesh mesh) : mesh_(std::move(mesh)) {
  order_.resize(mesh_.triangles.size());
  for (std::uint32_t i = 0; i < order_.size(); ++i) order_[i] = i;
  nodes_.reserve(2 * order_.size() / 4 + 2);
  if (!order_.empty()) Build(0, static_cast<std::uint32_t>(order_.size()), 0);
}

std::uint32_t MeshDistanceQuery::Build(std::uint32_t first, std::uint32_t count, int depth) {
  const auto id = static_cast<std::uint32_t>(nodes_.size());
  nodes_.push_back(Node{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0, 0, 0, 0});
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::uint32_t k = first; k < first + count; ++k) {
    for (auto v : mesh_.triangles[order_[k]]) {
      lo = lo.cwiseMin(mesh_.vertices[v]);
      hi = hi.cwiseMax(mesh_.vertices[v]);
    }
  }
  if (count <= 4 || depth > 60) {
    nodes_[id] = {lo, hi, first, count, 0, 0};
    return id;
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  auto centroid = [&](std::uint32_t t) {
    const auto& tri = mesh_.triangles[t];
    return mesh_.vertices[tri[0]][axis] + mesh_.vertices[tri[1]][axis] +
           mesh_.vertices[tri[2]][axis];
  };
  const std::uint32_t half = count / 2;
  std::nth_element(order_.begin() + first, order_.begin() + first + half,
                   order_.begin() + first + count,
                   [&](std::uint32_t a, std::uint32_t b) { return centroid(a) < centroid(b); });
  const std::uint32_t left = Build(first, half, depth + 1);
  const std::uint32_t right = Build(first + half, count - half, depth + 1);
  nodes_[id] = {lo, hi, first, 0, left, right};
  return id;
}

double MeshDistanceQuery::Distance(const Eigen::Vector3d& point) const {
  std::uint32_t triangle = 0;
  return Distance(point, &triangle);
}

double MeshDistanceQuery::Distance(const Eigen::Vector3d& point, std::uint32_t* triangle) const {
  if (nodes_.empty()) return std::numeric_limits<double>::infinity();
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (BoxDistanceSquared(point, node.lo, node.hi) >= best) continue;
    if (node.count > 0) {
      for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
        const auto& t = mesh_.triangles[order_[k]];
        const Eigen::Vector3d q = ClosestPointOnTriangle(point, mesh_.vertices[t[0]],
                                                         mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
        const double d2 = (q - point).squaredNorm();
        if (d2 < best) {
          best = d2;
          *triangle = order_[k];
        }
      }
      continue;
    }
    const Node& l = nodes_[node.left];
    const Node& r = nodes_[node.right];
    const double dl = BoxDistanceSquared(point, l.lo, l.hi);
    const double dr = BoxDistanceSquared(point, r.lo, r.hi);
    // Visit the nearer child first (pushed last).
    if (dl < dr) {
      stack[top++] = node.right;
      stack[top++] = node.left;
    } else {
      stack[top++] = node.left;
      stack[top++] = node.right;
    }
  }
  return std::sqrt(best);
}

bool MeshDistanceQuery::WithinDistance(const Eigen::Vector3d& point, double bound) const {
  if (nodes_.empty() || !(bound >= 0.0)) return false;
  // Box distances are lower bounds up to rounding; the slack keeps every box that could
  // hold a triangle with sqrt(d²) <= bound (Distance returns sqrt of the smallest d²).
  const double prune2 = bound * bound * (1.0 + 1e-9);
  std::uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (BoxDistanceSquared(point, node.lo, node.hi) > prune2) continue;
    if (node.count > 0) {
      for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
        const auto& t = mesh_.triangles[order_[k]];
        const Eigen::Vector3d q = ClosestPointOnTriangle(point, mesh_.vertices[t[0]],
                                                         mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
        if (std::sqrt((q - point).squaredNorm()) <= bound) return true;
      }
      continue;
    }
    const bool left_first = BoxDistanceSquared(point, nodes_[node.left].lo, nodes_[node.left].hi) <
                            BoxDistanceSquared(point, nodes_[node.right].lo, nodes_[node.right].hi);
    stack[top++] = left_first ? node.right : node.left;
    stack[top++] = left_first ? node.left : node.right;
  }
  return false;
}

std::vector<Eigen::Vector3d> SampleSurface(const TriangleMesh& mesh, std::size_t count,
                                           std::uint32_t seed) {
  std::vector<Eigen::Vector3d> points = mesh.vertices;
  if (mesh.triangles.empty() || count == 0) return points;
  std::vector<double> cumulative(mesh.triangles.size());
  double total = 0.0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    total += 0.5 * (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                       .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]])
                       .norm();
    cumulative[t] = total;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t s = 0; s < count; ++s) {
    const double pick = u(rng) * total;
    const std::size_t t = static_cast<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin());
    const auto& tri = mesh.triangles[std::min(t, mesh.triangles.size() - 1)];
    double a = u(rng);
    double b = u(rng);
    if (a + b > 1.0) {
      a = 1.0 - a;
      b = 1.0 - b;
    }
    const Eigen::Vector3d& p0 = mesh.vertices[tri[0]];
    points.push_back(p0 + a * (mesh.vertices[tri[1]] - p0) + b * (mesh.vertices[tri[2]] - p0));
  }
  return points;
}

namespace {

// Hausdorff from `samples` to the input solid; `skip` drops samples not on the surface.
template <typename Skip>
double HausdorffToSolid(const TriangleMesh& input, const MeshDistanceQuery& query,
                        const std::vector<Eigen::Vector3d>& samples, Skip&& skip) {
  double worst = 0.0;
  for (const auto& p : samples) {
    const double d = query.Distance(p);
    if (d <= worst) continue;
    if (skip(p)) continue;
    if (InsideMesh(input, p)) continue;  // inside the input solid: distance 0
    worst = d;
  }
  return worst;
}

}  // namespace

ApproximationReport MeasureApproximation(const TriangleMesh& input, const TriangleMesh& approx,
                                         const MeasureOptions& options) {
  ApproximationReport report;
  report.diagonal = BoundingBoxDiagonal(input);
  const double tol = options.tolerance * report.diagonal;
  const MeshDistanceQuery approx_query(approx);
  for (std::size_t i : TestedVertices(input, options.max_vertices)) {
    ++report.vertices_tested;
    const Eigen::Vector3d& p = input.vertices[i];
    if (WindingNumber(approx, p) >= 0.5) continue;
    const double d = approx_query.Distance(p);
    if (d <= tol) continue;
    if (WindingNumber(input, p) <= 0.0) ++report.vertices_outside_inverted;
    ++report.vertices_outside;
    report.max_outside_distance = std::max(report.max_outside_distance, d);
  }
  const MeshDistanceQuery input_query(input);
  const auto samples = SampleSurface(approx, options.samples, options.seed);
  report.samples = samples.size();
  report.hausdorff =
      HausdorffToSolid(input, input_query, samples, [](const Eigen::Vector3d&) { return false; });
  return report;
}

ApproximationReport MeasureApproximation(const TriangleMesh& input, const ConvexSet& approx,
                                         const MeasureOptions& options) {
  ApproximationReport report;
  report.diagonal = BoundingBoxDiagonal(input);
  const double tol = options.tolerance * report.diagonal;
  for (std::size_t i : TestedVertices(input, options.max_vertices)) {
    ++report.vertices_tested;
    const Eigen::Vector3d& p = input.vertices[i];
    if (InsideConvexSet(approx, p, tol)) continue;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& piece : approx) {
      double violation = 0.0;
      for (const auto& plane : piece.planes) {
        violation = std::max(violation, plane.head<3>().dot(p) + plane.w());
      }
      best = std::min(best, violation);  // a lower bound of the distance to the piece
    }
    ++report.vertices_outside;
    report.max_outside_distance = std::max(report.max_outside_distance, best);
  }
  const MeshDistanceQuery input_query(input);
  double total_area = 0.0;
  std::vector<TriangleMesh> meshes;
  for (const auto& piece : approx) {
    meshes.push_back(ConvexToMesh(piece));
    for (const auto& t : meshes.back().triangles) {
      const auto& v = meshes.back().vertices;
      total_area += 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
    }
  }
  double worst = 0.0;
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    double area = 0.0;
    for (const auto& t : meshes[k].triangles) {
      const auto& v = meshes[k].vertices;
      area += 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
    }
    const auto count = static_cast<std::size_t>(
        std::ceil(static_cast<double>(options.samples) * area / std::max(total_area, 1e-300)));
    const auto samples = SampleSurface(meshes[k], count, options.seed + static_cast<std::uint32_t>(k));
    report.samples += samples.size();
    const double piece_worst = HausdorffToSolid(input, input_query, samples, [&](const Eigen::Vector3d& p) {
      // Strictly inside another piece: not on the union's surface.
      for (std::size_t j = 0; j < approx.size(); ++j) {
        if (j != k && ConvexContains(approx[j], p, -1e-9 * report.diagonal)) return true;
      }
      return false;
    });
    worst = std::max(worst, piece_worst);
  }
  report.hausdorff = worst;
  return report;
}

}  // namespace kaboum::geometry
