#include "kaboum/geometry/mesh_shapes.h"

#include <cmath>
#include <map>
#include <random>

#include <Eigen/Geometry>

namespace kaboum::geometry {

TriangleMesh MakeIcosphere(double radius, int level) {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh m;
  m.vertices = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0}, {0, -1, phi}, {0, 1, phi},
                {0, -1, -phi}, {0, 1, -phi}, {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& v : m.vertices) v.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
      const auto id = static_cast<std::uint32_t>(m.vertices.size() - 1);
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    next.reserve(m.triangles.size() * 4);
    for (const auto& t : m.triangles) {
      const auto ab = midpoint(t[0], t[1]);
      const auto bc = midpoint(t[1], t[2]);
      const auto ca = midpoint(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({t[1], bc, ab});
      next.push_back({t[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    m.triangles = std::move(next);
  }
  for (auto& v : m.vertices) v *= radius;
  return m;
}

TriangleMesh MakeTorus(double R, double r, int nu, int nv) {
  TriangleMesh m;
  for (int i = 0; i < nu; ++i) {
    const double u = 2.0 * M_PI * i / nu;
    for (int j = 0; j < nv; ++j) {
      const double v = 2.0 * M_PI * j / nv;
      m.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
                              r * std::sin(v));
    }
  }
  auto id = [&](int i, int j) {
    return static_cast<std::uint32_t>(((i + nu) % nu) * nv + (j + nv) % nv);
  };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

TriangleMesh MakeBox(const Eigen::Vector3d& h, int n) {
  TriangleMesh m;
  std::map<std::array<long, 3>, std::uint32_t> index;
  auto vertex = [&](const Eigen::Vector3d& grid) {
    const std::array<long, 3> key = {std::lround(grid.x()), std::lround(grid.y()),
                                     std::lround(grid.z())};
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    const auto id = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.push_back((grid / n - Eigen::Vector3d::Ones()).cwiseProduct(h));
    index.emplace(key, id);
    return id;
  };
  // Six faces: axis, sign; grid coordinates run 0..2n.
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const int u_axis = (axis + 1) % 3;
      const int v_axis = (axis + 2) % 3;
      for (int i = 0; i < 2 * n; ++i) {
        for (int j = 0; j < 2 * n; ++j) {
          auto corner = [&](int di, int dj) {
            Eigen::Vector3d g;
            g[axis] = sign > 0 ? 2 * n : 0;
            g[u_axis] = i + di;
            g[v_axis] = j + dj;
            return vertex(g);
          };
          const auto a = corner(0, 0);
          const auto b = corner(1, 0);
          const auto c = corner(1, 1);
          const auto d = corner(0, 1);
          if (sign > 0) {
            m.triangles.push_back({a, b, c});
            m.triangles.push_back({a, c, d});
          } else {
            m.triangles.push_back({a, c, b});
            m.triangles.push_back({a, d, c});
          }
        }
      }
    }
  }
  return m;
}

TriangleMesh MakeBlob(int level, double roughness, std::uint32_t seed) {
  TriangleMesh m = MakeIcosphere(1.0, level);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d dirs[6];
  double phase[6];
  for (int k = 0; k < 6; ++k) {
    dirs[k] = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * (1.0 + 2.0 * k / 6.0);
    phase[k] = u(rng) * M_PI;
  }
  for (auto& v : m.vertices) {
    double f = 0.0;
    for (int k = 0; k < 6; ++k) f += std::sin(3.0 * dirs[k].dot(v) + phase[k]) / 6.0;
    v *= 1.0 + roughness * f + 0.02 * roughness * u(rng);
  }
  return m;
}

void AppendMesh(TriangleMesh& mesh, const TriangleMesh& other, const Eigen::Vector3d& offset) {
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const auto& v : other.vertices) mesh.vertices.push_back(v + offset);
  for (const auto& t : other.triangles) mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

}  // namespace kaboum::geometry
