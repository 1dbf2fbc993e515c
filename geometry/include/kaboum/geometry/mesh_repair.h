#pragma once
/// @file
/// Cleaning of messy triangle soups (STL exports, scans) into indexed meshes the bounding
/// algorithms can work on, and a topology summary used to check that they keep closed
/// meshes closed and manifold.
///
/// "Inside" (used by every module): a point x is inside a mesh iff its generalised winding
/// number w(x) ≥ 1/2 (see mesh_metrics.h). For a closed, consistently oriented mesh this is
/// the usual solid; for open meshes, double-sided sheets or several overlapping solids it
/// is a well-defined, orientation-aware extension.

#include <cstddef>
#include <string>

#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Options of RepairMesh.
struct MeshRepairOptions {
  /// Vertices closer than this fraction of the bounding-box diagonal are welded (snapped to
  /// a grid of that pitch, so the move is at most this much). Default 1e-10; 0 welds only
  /// bit-identical coordinates. Range [0, 1e-3].
  double weld_tolerance = 1e-10;
  /// Drop triangles with a repeated vertex or zero area (exactly zero cross product).
  bool drop_degenerate = true;
  /// Drop a triangle identical to an earlier one (same vertices, same orientation).
  bool drop_duplicates = true;
  /// Flip triangles so that each edge-connected manifold patch is consistently oriented
  /// and each patch encloses positive volume.
  bool orient_consistently = true;
};

/// What RepairMesh changed and found.
struct MeshRepairReport {
  std::size_t input_vertices = 0;
  std::size_t input_triangles = 0;
  std::size_t welded_vertices = 0;        ///< vertices merged into another one
  std::size_t unreferenced_vertices = 0;  ///< vertices used by no kept triangle, removed
  std::size_t degenerate_triangles = 0;   ///< dropped
  std::size_t duplicate_triangles = 0;    ///< dropped
  std::size_t opposite_pairs = 0;         ///< double-sided faces found (kept)
  std::size_t flipped_triangles = 0;      ///< re-oriented
  std::size_t components = 0;             ///< edge-connected patches after repair
  std::size_t boundary_edges = 0;         ///< edges with one triangle (holes)
  std::size_t nonmanifold_edges = 0;      ///< edges with more than two triangles
  /// One line, e.g. "welded 1234 vertices, dropped 2 degenerate triangles, 3 holes".
  std::string Summary() const;
};

/// Welds, drops degenerate/duplicate triangles, removes unreferenced vertices and fixes
/// orientation in place. Throws InvalidArgument if a coordinate is not finite (naming the
/// vertex) or the options are out of range. O(n log n).
MeshRepairReport RepairMesh(TriangleMesh& mesh, const MeshRepairOptions& options = {});

/// Edge-based topology of a mesh.
struct MeshTopology {
  std::size_t vertices = 0;  ///< referenced vertices
  std::size_t edges = 0;
  std::size_t triangles = 0;
  std::size_t boundary_edges = 0;
  std::size_t nonmanifold_edges = 0;
  std::size_t inconsistent_edges = 0;  ///< two triangles traverse the edge the same way
  std::size_t nonmanifold_vertices = 0;  ///< vertex whose triangle fan is not one disk/fan
  /// V - E + F over referenced vertices.
  long euler_characteristic = 0;
  /// Closed: no boundary edge, every edge has exactly two triangles, oriented consistently.
  bool closed() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && inconsistent_edges == 0;
  }
  /// Closed and every vertex's fan is a single disk.
  bool closed_manifold() const { return closed() && nonmanifold_vertices == 0; }
};

/// Computes the topology summary. O(n log n).
MeshTopology AnalyzeTopology(const TriangleMesh& mesh);

}  // namespace kaboum::geometry
