#pragma once
/// @file
/// ε-enlarged and ε-trimmed convex sets (paper §4.3): for a collision predicate the
/// enlarged set contains every point within ε of the polytope; for an inclusion predicate
/// the trimmed set contains only points at least ε deep inside it. Both are again
/// `ConvexPolytope`s (vertices + unit outward planes + faces).

#include "kaboum/geometry/convex.h"

namespace kaboum::geometry {

/// Options of EnlargeConvex.
struct EnlargeOptions {
  /// The ball is replaced by a polytope Q circumscribing it: level 0 is an icosahedron
  /// (12 vertices, Q ⊆ 1.26·ball), level 1 a once-subdivided one (42 vertices,
  /// Q ⊆ 1.08·ball), level 2 has 162 vertices (Q ⊆ 1.02·ball). Range [0, 2], default 0.
  int sphere_level = 0;
};

/// The Minkowski sum P ⊕ ε·Q, where Q circumscribes the unit ball. Guarantee:
/// P ⊕ B(ε) ⊆ result ⊆ P ⊕ B(ρ·ε) with ρ = EnlargementOvershoot(level) (up to rounding,
/// ≤ 1e-12 · diagonal). Throws InvalidArgument for ε < 0, a non-finite ε, an empty
/// polytope or a level outside [0, 2]. ε = 0 returns the hull of P's vertices.
/// Cost: one convex hull of |V|·|Q| points.
ConvexPolytope EnlargeConvex(const ConvexPolytope& polytope, double epsilon,
                             const EnlargeOptions& options = {});

/// ρ: the circumradius of the level's circumscribing polytope Q over its inradius (1).
double EnlargementOvershoot(int sphere_level);

/// The ε-erosion {x : n_i·x + d_i + ε ≤ 0 for every plane i}: exactly the points whose
/// ε-ball lies in P (planes are unit). Its vertices are found by a dual convex hull around
/// an interior point. Returns an empty polytope (no vertices) when the erosion is empty or
/// thinner than 1e-9 · diagonal (also when the interior-point search finds no point that
/// deep; conservative for inclusion). Throws InvalidArgument for ε < 0 or non-finite.
ConvexPolytope TrimConvex(const ConvexPolytope& polytope, double epsilon);

}  // namespace kaboum::geometry
