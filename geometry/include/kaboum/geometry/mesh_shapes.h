#pragma once
/// @file
/// Procedural test and demo meshes (closed, outward-oriented, welded unless noted), so
/// tests, benchmarks and demos run from a fresh clone without external data.

#include <cstdint>

#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Icosphere of `radius` centred at the origin, `level` subdivisions (20·4^level triangles).
TriangleMesh MakeIcosphere(double radius, int level);

/// Torus around the z axis: tube radius `r` at distance `R`; `nu` × `nv` quads.
TriangleMesh MakeTorus(double R, double r, int nu, int nv);

/// Axis-aligned box with half-extents `h`, each face split into `n`×`n` quads.
TriangleMesh MakeBox(const Eigen::Vector3d& h, int n);

/// A star-shaped lumpy blob: an icosphere whose radii are perturbed by a smooth random
/// field (seeded) of relative amplitude `roughness` (e.g. 0.3) plus per-vertex noise.
TriangleMesh MakeBlob(int level, double roughness, std::uint32_t seed);

/// Translates a copy of `mesh` by `offset` and appends it (several solids in one mesh).
void AppendMesh(TriangleMesh& mesh, const TriangleMesh& other, const Eigen::Vector3d& offset);

}  // namespace kaboum::geometry
