#include "kaboum/geometry/mesh_repair.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <sstream>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "kaboum/common/error.h"
#include "mesh_internal.h"

namespace kaboum::geometry {
namespace internal {

std::vector<HalfEdgeRecord> CollectHalfEdges(const TriangleMesh& mesh) {
  std::vector<HalfEdgeRecord> edges;
  edges.reserve(mesh.triangles.size() * 3);
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = tri[k];
      const std::uint32_t b = tri[(k + 1) % 3];
      edges.push_back({EdgeKey(a, b), t, static_cast<std::uint8_t>(k), a < b});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const HalfEdgeRecord& x, const HalfEdgeRecord& y) {
    return x.key != y.key ? x.key < y.key : x.triangle < y.triangle;
  });
  return edges;
}

}  // namespace internal

namespace {

using internal::EdgeKey;

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t Find(std::uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void Unite(std::uint32_t a, std::uint32_t b) { parent[Find(a)] = Find(b); }
};

void Flip(std::array<std::uint32_t, 3>& tri) { std::swap(tri[1], tri[2]); }

}  // namespace

std::string MeshRepairReport::Summary() const {
  std::ostringstream out;
  out << input_vertices << " vertices / " << input_triangles << " triangles in";
  if (welded_vertices) out << ", welded " << welded_vertices << " vertices";
  if (unreferenced_vertices) out << ", removed " << unreferenced_vertices << " unused vertices";
  if (degenerate_triangles) out << ", dropped " << degenerate_triangles << " degenerate triangles";
  if (duplicate_triangles) out << ", dropped " << duplicate_triangles << " duplicate triangles";
  if (opposite_pairs) out << ", " << opposite_pairs << " double-sided faces";
  if (flipped_triangles) out << ", flipped " << flipped_triangles << " triangles";
  out << ", " << components << " component(s)";
  if (boundary_edges) out << ", " << boundary_edges << " boundary edges";
  if (nonmanifold_edges) out << ", " << nonmanifold_edges << " non-manifold edges";
  return out.str();
}

MeshRepairReport RepairMesh(TriangleMesh& mesh, const MeshRepairOptions& options) {
  if (!(options.weld_tolerance >= 0.0 && options.weld_tolerance <= 1e-3)) {
    throw InvalidArgument("RepairMesh: weld_tolerance = " +
                          std::to_string(options.weld_tolerance) + ", expected [0, 1e-3]");
  }
  MeshRepairReport report;
  report.input_vertices = mesh.vertices.size();
  report.input_triangles = mesh.triangles.size();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    if (!v.allFinite()) {
      std::ostringstream out;
      out << "vertex " << i << " has a non-finite coordinate (" << v.transpose()
          << "), expected finite numbers";
      throw InvalidArgument(out.str());
    }
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (auto idx : mesh.triangles[t]) {
      if (idx >= mesh.vertices.size()) {
        throw InvalidArgument("triangle " + std::to_string(t) + " references vertex " +
                              std::to_string(idx) + ", expected < " +
                              std::to_string(mesh.vertices.size()));
      }
    }
  }
  // 1. Weld: snap to a grid of pitch tol (or exact coordinates) and merge equal keys.
  const double diag = mesh.vertices.empty() ? 0.0 : (hi - lo).norm();
  const double pitch = options.weld_tolerance * diag;
  std::vector<std::uint32_t> remap(mesh.vertices.size());
  {
    std::vector<std::uint32_t> order(mesh.vertices.size());
    std::iota(order.begin(), order.end(), 0u);
    std::vector<Eigen::Vector3d> keys(mesh.vertices.size());
    for (std::size_t i = 0; i < keys.size(); ++i) {
      keys[i] = pitch > 0.0 ? Eigen::Vector3d(((mesh.vertices[i] - lo) / pitch).array().round())
                            : mesh.vertices[i];
    }
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      const auto& ka = keys[a];
      const auto& kb = keys[b];
      if (ka.x() != kb.x()) return ka.x() < kb.x();
      if (ka.y() != kb.y()) return ka.y() < kb.y();
      if (ka.z() != kb.z()) return ka.z() < kb.z();
      return a < b;
    });
    for (std::size_t k = 0; k < order.size(); ++k) {
      if (k > 0 && keys[order[k]] == keys[order[k - 1]]) {
        remap[order[k]] = remap[order[k - 1]];
        ++report.welded_vertices;
      } else {
        remap[order[k]] = order[k];
      }
    }
  }
  // 2. Drop degenerate and duplicate triangles.
  std::vector<std::array<std::uint32_t, 3>> kept;
  kept.reserve(mesh.triangles.size());
  for (auto tri : mesh.triangles) {
    for (auto& idx : tri) idx = remap[idx];
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
      if (options.drop_degenerate) {
        ++report.degenerate_triangles;
        continue;
      }
    } else if (options.drop_degenerate) {
      const Eigen::Vector3d& a = mesh.vertices[tri[0]];
      const Eigen::Vector3d cross = (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a);
      if (cross.squaredNorm() == 0.0) {
        ++report.degenerate_triangles;
        continue;
      }
    }
    kept.push_back(tri);
  }
  {
    // Canonical rotation (smallest index first) keeps orientation; sorting finds copies.
    std::vector<std::pair<std::array<std::uint32_t, 3>, std::uint32_t>> canon(kept.size());
    for (std::uint32_t t = 0; t < kept.size(); ++t) {
      auto c = kept[t];
      while (c[0] > c[1] || c[0] > c[2]) c = {c[1], c[2], c[0]};
      canon[t] = {c, t};
    }
    std::sort(canon.begin(), canon.end());
    std::vector<char> drop(kept.size(), 0);
    for (std::size_t k = 1; k < canon.size(); ++k) {
      if (canon[k].first == canon[k - 1].first && options.drop_duplicates) {
        drop[canon[k].second] = 1;
        ++report.duplicate_triangles;
      }
    }
    // Opposite pairs: same vertex set, reversed orientation.
    std::vector<std::array<std::uint32_t, 3>> sets;
    for (std::uint32_t t = 0; t < kept.size(); ++t) {
      if (drop[t]) continue;
      auto s = kept[t];
      std::sort(s.begin(), s.end());
      sets.push_back(s);
    }
    std::sort(sets.begin(), sets.end());
    for (std::size_t k = 1; k < sets.size(); ++k) {
      if (sets[k] == sets[k - 1]) ++report.opposite_pairs;
    }
    std::size_t w = 0;
    for (std::uint32_t t = 0; t < kept.size(); ++t) {
      if (!drop[t]) kept[w++] = kept[t];
    }
    kept.resize(w);
  }
  // 3. Compact vertices.
  {
    std::vector<std::uint32_t> index(mesh.vertices.size(), UINT32_MAX);
    std::vector<Eigen::Vector3d> vertices;
    for (auto& tri : kept) {
      for (auto& idx : tri) {
        if (index[idx] == UINT32_MAX) {
          index[idx] = static_cast<std::uint32_t>(vertices.size());
          vertices.push_back(mesh.vertices[idx]);
        }
        idx = index[idx];
      }
    }
    report.unreferenced_vertices =
        mesh.vertices.size() - report.welded_vertices - vertices.size();
    mesh.vertices = std::move(vertices);
    mesh.triangles = std::move(kept);
  }
  // 4. Orientation: BFS across manifold edges, then make each patch's volume positive.
  const std::size_t nt = mesh.triangles.size();
  const auto half_edges = internal::CollectHalfEdges(mesh);
  std::vector<std::vector<std::pair<std::uint32_t, bool>>> neighbours(nt);
  for (std::size_t k = 0; k < half_edges.size();) {
    std::size_t j = k;
    while (j < half_edges.size() && half_edges[j].key == half_edges[k].key) ++j;
    if (j - k == 1) ++report.boundary_edges;
    if (j - k > 2) ++report.nonmanifold_edges;
    if (j - k == 2) {
      const auto& e0 = half_edges[k];
      const auto& e1 = half_edges[k + 1];
      const bool same_direction = e0.forward == e1.forward;
      neighbours[e0.triangle].emplace_back(e1.triangle, same_direction);
      neighbours[e1.triangle].emplace_back(e0.triangle, same_direction);
    }
    k = j;
  }
  std::vector<int> component(nt, -1);
  std::vector<char> flip(nt, 0);
  std::vector<std::uint32_t> queue;
  int num_components = 0;
  for (std::uint32_t seed = 0; seed < nt; ++seed) {
    if (component[seed] >= 0) continue;
    const int c = num_components++;
    component[seed] = c;
    queue.assign(1, seed);
    std::vector<std::uint32_t> members;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const std::uint32_t t = queue[q];
      members.push_back(t);
      for (auto [u, same] : neighbours[t]) {
        if (component[u] >= 0) continue;
        component[u] = c;
        // Consistent neighbours traverse the shared edge in opposite directions.
        flip[u] = static_cast<char>(flip[t] ^ (same ? 1 : 0));
        queue.push_back(u);
      }
    }
    if (!options.orient_consistently) {
      std::fill(flip.begin(), flip.end(), 0);
      continue;
    }
    // Signed volume about the patch centroid (exact sign is what matters).
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (auto t : members) centre += mesh.vertices[mesh.triangles[t][0]];
    centre /= static_cast<double>(members.size());
    double volume = 0.0;
    for (auto t : members) {
      auto tri = mesh.triangles[t];
      if (flip[t]) Flip(tri);
      const Eigen::Vector3d a = mesh.vertices[tri[0]] - centre;
      const Eigen::Vector3d b = mesh.vertices[tri[1]] - centre;
      const Eigen::Vector3d cc = mesh.vertices[tri[2]] - centre;
      volume += a.dot(b.cross(cc));
    }
    if (volume < 0.0) {
      for (auto t : members) flip[t] ^= 1;
    }
  }
  report.components = static_cast<std::size_t>(num_components);
  if (options.orient_consistently) {
    for (std::size_t t = 0; t < nt; ++t) {
      if (flip[t]) {
        Flip(mesh.triangles[t]);
        ++report.flipped_triangles;
      }
    }
  }
  return report;
}

MeshTopology AnalyzeTopology(const TriangleMesh& mesh) {
  MeshTopology topo;
  topo.triangles = mesh.triangles.size();
  std::vector<char> used(mesh.vertices.size(), 0);
  for (const auto& tri : mesh.triangles) {
    for (auto idx : tri) used[idx] = 1;
  }
  topo.vertices = static_cast<std::size_t>(std::count(used.begin(), used.end(), 1));
  const auto half_edges = internal::CollectHalfEdges(mesh);
  UnionFind corners(mesh.triangles.size() * 3);
  for (std::size_t k = 0; k < half_edges.size();) {
    std::size_t j = k;
    while (j < half_edges.size() && half_edges[j].key == half_edges[k].key) ++j;
    ++topo.edges;
    if (j - k == 1) ++topo.boundary_edges;
    if (j - k > 2) ++topo.nonmanifold_edges;
    if (j - k == 2) {
      const auto& e0 = half_edges[k];
      const auto& e1 = half_edges[k + 1];
      if (e0.forward == e1.forward) ++topo.inconsistent_edges;
      // Join the corners of both endpoints across this edge.
      const auto& t0 = mesh.triangles[e0.triangle];
      const auto& t1 = mesh.triangles[e1.triangle];
      for (std::uint32_t endpoint : {t0[e0.corner], t0[(e0.corner + 1) % 3]}) {
        int c0 = -1;
        int c1 = -1;
        for (int m = 0; m < 3; ++m) {
          if (t0[m] == endpoint) c0 = m;
          if (t1[m] == endpoint) c1 = m;
        }
        corners.Unite(e0.triangle * 3 + c0, e1.triangle * 3 + c1);
      }
    }
    k = j;
  }
  std::unordered_map<std::uint32_t, std::uint32_t> first_root;
  std::vector<char> bad(mesh.vertices.size(), 0);
  std::vector<std::uint32_t> root_of(mesh.vertices.size(), UINT32_MAX);
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int m = 0; m < 3; ++m) {
      const std::uint32_t v = mesh.triangles[t][m];
      const std::uint32_t r = corners.Find(t * 3 + m);
      if (root_of[v] == UINT32_MAX) {
        root_of[v] = r;
      } else if (root_of[v] != r) {
        bad[v] = 1;
      }
    }
  }
  topo.nonmanifold_vertices = static_cast<std::size_t>(std::count(bad.begin(), bad.end(), 1));
  topo.euler_characteristic = static_cast<long>(topo.vertices) - static_cast<long>(topo.edges) +
                              static_cast<long>(topo.triangles);
  return topo;
}

namespace internal {

std::vector<char> IrregularVertices(const TriangleMesh& mesh) {
  std::vector<char> bad(mesh.vertices.size(), 0);
  const auto half_edges = CollectHalfEdges(mesh);
  UnionFind corners(mesh.triangles.size() * 3);
  for (std::size_t k = 0; k < half_edges.size();) {
    std::size_t j = k;
    while (j < half_edges.size() && half_edges[j].key == half_edges[k].key) ++j;
    const auto& e0 = half_edges[k];
    const auto& t0 = mesh.triangles[e0.triangle];
    const std::uint32_t a = t0[e0.corner];
    const std::uint32_t b = t0[(e0.corner + 1) % 3];
    if (j - k != 2 || half_edges[k].forward == half_edges[k + 1].forward) {
      bad[a] = 1;
      bad[b] = 1;
    } else {
      const auto& e1 = half_edges[k + 1];
      const auto& t1 = mesh.triangles[e1.triangle];
      for (std::uint32_t endpoint : {a, b}) {
        int c0 = 0;
        int c1 = 0;
        for (int m = 0; m < 3; ++m) {
          if (t0[m] == endpoint) c0 = m;
          if (t1[m] == endpoint) c1 = m;
        }
        corners.Unite(e0.triangle * 3 + c0, e1.triangle * 3 + c1);
      }
    }
    k = j;
  }
  std::vector<std::uint32_t> root_of(mesh.vertices.size(), UINT32_MAX);
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int m = 0; m < 3; ++m) {
      const std::uint32_t v = mesh.triangles[t][m];
      const std::uint32_t r = corners.Find(t * 3 + m);
      if (root_of[v] == UINT32_MAX) {
        root_of[v] = r;
      } else if (root_of[v] != r) {
        bad[v] = 1;
      }
    }
  }
  return bad;
}

}  // namespace internal
}  // namespace kaboum::geometry
