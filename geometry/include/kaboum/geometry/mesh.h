#pragma once
/// @file
/// Triangle meshes: the input and output type of every mesh algorithm in kaboum_geometry.
/// Triangles are counter-clockwise seen from outside, so (p1 - p0) x (p2 - p0) points out
/// (paper §3.1). Units are metres; coordinates are in the mesh's own frame unless a name
/// says otherwise.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace kaboum::geometry {

/// An indexed triangle mesh. Plain data: algorithms take it by const& and return new ones.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  std::size_t num_vertices() const { return vertices.size(); }
  std::size_t num_triangles() const { return triangles.size(); }
};

}  // namespace kaboum::geometry
