#pragma once
/// @file
/// Bounding convex decomposition (paper §4.1.2): a union of convex polytopes that encloses
/// a mesh, each piece within ε of it.
///
/// Pipeline: (1) bounding mesh simplification of the input with ε₁ = simplify_share·ε;
/// (2) segmentation of that bounding mesh B by recursive axis-aligned splitting of space
/// into boxes until each box's piece hull is within ε₂ = concavity_share·ε of B's solid,
/// then greedy merging of adjacent pieces while the merged hull stays within ε₂;
/// (3) reduction of each hull with the bounding mesh algorithm (ε₃ = the rest of ε) and
/// re-hulling; (4) greedy merging of adjacent reduced hulls while the merged hull stays
/// within ε₂ + ε₃ of B's solid (sampled; merged hulls are not reduced again). The hull of a box's
/// piece is built from the vertices of B's triangles clipped to the box plus the box corners inside
/// B: for a closed B the solid B ∩ box lies in that hull (a compact set lies in the hull of its
/// boundary, applied to the solid, its box faces and box edges), so the union of pieces encloses B
/// ⊇ input. Errors add up: every piece point is within ε₁ + ε₂ + ε₃ = ε of the input (ε₂, and ε₂ +
/// ε₃ for step 4, are checked by sampling).

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <limits>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Where a certified repair is (DecompositionOptions::progress), after each repaired piece.
struct RepairProgress {
  int round = 0;             ///< 1-based repair round
  std::size_t repaired = 0;  ///< pieces of this round repaired so far
  std::size_t over = 0;      ///< pieces of this round over ε
  std::size_t pieces = 0;    ///< pieces of the result so far
  double seconds = 0.0;      ///< thread CPU time since the certification started
};

/// Options of ComputeBoundingConvexDecomposition.
struct DecompositionOptions {
  /// Total error bound ε in metres (> 0). Default 0.03 (the paper's operating point).
  double epsilon = 0.03;
  /// Share of ε for the initial bounding mesh. Default 0.3.
  double simplify_share = 0.3;
  /// Share of ε for the segmentation (hull vs bounding mesh). Default 0.5. The rest of ε
  /// (default 0.2) goes to the per-piece hull reduction. Shares must be > 0, sum < 1.
  /// (0.3/0.5/0.2 gave the fewest pieces on the UR5 and Panda arms of 0.4/0.3/0.3 and it.)
  double concavity_share = 0.5;
  /// Deepest recursive split; pieces at this depth are kept even if they are not within
  /// ε₂ (reported in DecompositionStats::pieces_over_budget). Default 18.
  int max_depth = 18;
  /// Surface samples per hull when checking ε₂. Default 300.
  std::size_t samples_per_piece = 300;
  /// Merge adjacent pieces while the merged hull stays within ε₂. Default true.
  bool merge = true;
  /// (with merge) After the reduction, merge adjacent reduced hulls again while the merged
  /// hull stays within ε₂ + ε₃ of the bounding mesh's solid (sampled like ε₂); merged hulls
  /// are not reduced again. Default true.
  bool final_merge = true;
  /// Certify the result against the input (HausdorffCertifier: an upper bound of the
  /// one-sided distance from the union's boundary to the input solid, not a sample) and
  /// repair every piece over ε where it is — trimmed to the input, then cut through its
  /// witness until each part is within ε — until the whole result is within ε or
  /// `repair_rounds` rounds are spent; pieces within ε are kept. Default true.
  bool certify = true;
  /// Repair rounds (≥ 0). Default 4.
  int repair_rounds = 4;
  /// Certification tolerance as a fraction of ε: the bound is within this of the witness's
  /// distance. Range (0, 1); default 0.02.
  double certify_tolerance = 0.02;
  /// (with certify) Called after each repaired piece; empty (default): not called.
  std::function<void(const RepairProgress&)> progress;
};

/// Counts of one decomposition.
struct DecompositionStats {
  std::size_t input_vertices = 0;
  std::size_t input_triangles = 0;
  std::size_t bounding_mesh_vertices = 0;  ///< after step (1)
  std::size_t bounding_mesh_triangles = 0;
  std::size_t pieces_before_merge = 0;
  std::size_t pieces_before_final_merge = 0;  ///< after the reduction (step 3)
  std::size_t pieces = 0;
  std::size_t total_vertices = 0;      ///< sum over pieces after reduction
  std::size_t pieces_over_budget = 0;  ///< kept at max_depth although > ε₂
  /// (with certify) Certified upper bound of d(result → input) in metres (see
  /// hausdorff_certificate.h); NaN when not certified.
  double certified_hausdorff = std::numeric_limits<double>::quiet_NaN();
  /// (with certify) The distance of `witness` to the input: d(result → input) lies in
  /// [hausdorff_lower_bound, certified_hausdorff].
  double hausdorff_lower_bound = std::numeric_limits<double>::quiet_NaN();
  /// (with certify) A point of the union's boundary at hausdorff_lower_bound from the input.
  Eigen::Vector3d witness = Eigen::Vector3d::Zero();
  /// (with certify) certified_hausdorff ≤ ε.
  bool certified = false;
  /// Half the bounding-box diagonal of the largest connected set of the input's open edges
  /// (hole rims, non-manifold or inconsistently oriented edges), metres; 0 for a closed
  /// input.
  double largest_opening = 0.0;
  /// The pieces enclose the input's surface only, as thin slabs along it (no inside point
  /// is added): the input is open with an opening wider than ε/2 (largest_opening) and the
  /// decomposition with solid pieces (inside points where the winding number is ≥ 0.9)
  /// could not be certified within ε — a filled inside shows through such an opening
  /// farther than ε from the surface.
  bool surface_only = false;
  std::size_t repaired_pieces = 0;  ///< pieces over ε replaced by a repair
  int repair_rounds = 0;            ///< repair rounds run
  double certify_seconds = 0.0;     ///< thread CPU time of certification and repair
  double seconds = 0.0;
};

/// Decomposes `mesh` (welded, oriented: see RepairMesh) into bounding convex pieces, each
/// with vertices, planes and faces. Throws InvalidArgument for ε ≤ 0 / non-finite, shares
/// out of range or an empty mesh. Single-threaded; thread safe.
ConvexSet ComputeBoundingConvexDecomposition(const TriangleMesh& mesh,
                                             const DecompositionOptions& options,
                                             DecompositionStats* stats = nullptr);

}  // namespace kaboum::geometry
