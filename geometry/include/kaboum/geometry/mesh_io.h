#pragma once
/// @file
/// Mesh files in and out, through assimp. In: STL (ASCII/binary), OBJ, PLY, DAE, glTF/GLB
/// and anything else assimp reads; every solid of the file is flattened into one
/// `TriangleMesh` in the file's root frame (node transforms applied) and then repaired
/// (mesh_repair.h). Out: STL, PLY, OBJ, glTF/GLB chosen by extension.

#include <cstddef>
#include <filesystem>
#include <string>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"
#include "kaboum/geometry/mesh_repair.h"

namespace kaboum::geometry {

/// The bytes of a glTF 2.0 binary file (.glb) of a document `json` (its text, whose one
/// buffer is `bin`) and that buffer: the 12-byte header ("glTF", version 2, the file's
/// length), the JSON chunk padded with spaces and the BIN chunk padded with zeros, each to a
/// multiple of 4 bytes, every word little-endian. Every .glb KABouM writes is made by it
/// (SaveMesh / SaveConvexSet, the scene-and-plan export of tamp/gltf_export.h).
std::string GlbFile(std::string json, std::string bin);

/// Options of LoadMesh.
struct MeshLoadOptions {
  /// Repair applied after import.
  MeshRepairOptions repair;
  /// Multiply every coordinate by this (e.g. 0.001 for millimetre STL). Must be > 0.
  double scale = 1.0;
};

/// A loaded mesh and what was done to it.
struct LoadedMesh {
  TriangleMesh mesh;
  MeshRepairReport repair;
  std::size_t solids = 0;  ///< assimp meshes (solids / parts) in the file
};

/// Reads and repairs a mesh file.
/// Throws IoError naming the file and the problem when the file is missing, empty, of an
/// unknown format, malformed or truncated (assimp's message is included), has a
/// non-finite coordinate, or has no triangle of non-zero area. Thread safe (one assimp
/// importer per call).
LoadedMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

/// Writes a mesh; the format follows the extension: .stl (binary), .ply (binary), .obj,
/// .gltf, .glb. Only .obj keeps full double precision (written by hand with 17 digits and
/// read back exactly by LoadMesh, which recognises its "# kaboum" header);
/// the others store 32-bit floats: each vertex moves along the direction that moves its
/// incident triangles' planes out the most (a: the least cosine to their normals) by 2√3
/// float steps of the largest coordinate over a, and is rounded towards that side, so every
/// triangle's plane moves outwards at its corners and the written surface encloses the
/// computed one; a vertex that is a float32 point is kept, and one at a fold (no direction
/// with a ≥ 0.1) is kept when it is a float, else rounded to the float corner around it
/// that moves its planes in the least. .gltf/.glb are written by hand (one node per mesh,
/// no vertex joining). Returns the mesh as written (its float32 values). Throws IoError
/// (file and reason) for an unknown extension, a coordinate beyond the float32 range or a
/// write failure.
TriangleMesh SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path);

/// SaveMesh for a mesh that must enclose `encloses` (a bounding mesh and its input): in the
/// float32 formats the rounded mesh is checked before it is written, every vertex of
/// `encloses` inside it as `kaboum geometry check` decides (winding number ≥ ½ or within
/// 1e-9 · diagonal of the surface), and repaired where one is not (the written triangle
/// closest to it pushed out by a few more float steps, growing over up to eight rounds).
/// Throws IoError, writing nothing, when it cannot be repaired.
TriangleMesh SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path,
                      const TriangleMesh& encloses);

/// Writes a convex set as a scene with one node (and one mesh) per piece, named
/// "piece_<i>"; format by extension as SaveMesh (.glb recommended). In the 32-bit float
/// formats each piece is written as a convex hull of float32 points that contains the
/// computed piece grown by half a float step (√3/2 · u, u the float step of its largest
/// coordinate): its planes are pushed out by √3·u and the vertices of that polytope rounded
/// to the nearest float, which moves them by at most √3/2 · u; flat and needle-thin pieces
/// become slabs instead of collapsing. Each written piece is checked to contain every
/// vertex of the computed one before the file is written. Returns the pieces as written.
/// Throws IoError (nothing written) for a piece that is not a solid or cannot be rounded.
/// Precondition: each piece has `faces` (as ComputeConvexHull fills them).
ConvexSet SaveConvexSet(const ConvexSet& pieces, const std::filesystem::path& path);

}  // namespace kaboum::geometry
