#pragma once
/// @file
/// Bounding swept volumes of robot motions (paper §4.2, Eq. 2–4) and the swept predicates
/// (2) swept volume vs scene and (3) swept volume vs swept volume.
///
/// A motion is a joint-space polyline (consecutive configurations joined by straight lines
/// in q; Cartesian paths from path.h are dense polylines). For each link, each segment is
/// cut into sub-segments whose summed revolute step Σ|Δq_i| over the joints moving the link
/// is at most Δq = sqrt(8·δ/r_max) with the link's own r_max (RobotModel::link_reach), so by
/// Baginski's bound (Eq. 2) no point of the link leaves the chord of its path by more than
/// δ = `epsilon` / 2. Each convex piece then contributes conv(X(q_i)·V ∪ X(q_i+1)·V) — kept
/// implicit (support = max of both poses' supports) — with a margin equal to its own
/// certified deviation bound, so the union of (hull ⊕ ball(margin)) encloses the true swept
/// volume of the convex pieces. Prismatic joints add the bound |Δs|·Σ|Δθ|/4 per sub-segment.
/// Held objects sweep with the link holding them.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "kaboum/geometry/broad_phase.h"
#include "kaboum/geometry/gjk.h"
#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/predicates.h"

namespace kaboum::geometry {

/// Options of ComputeSweptVolume.
struct SweptVolumeOptions {
  /// Precision ε (m, > 0): half goes to the path discretisation (each piece's chord
  /// deviation bound δ ≤ ε/2, its GJK margin), leaving ε/2 for the hulls' own excess.
  /// Default 0.01.
  double epsilon = 0.01;
  /// Refuse motions needing more sub-segments than this per link and segment (throws
  /// kaboum::LimitExceeded). Default 100000.
  int max_subsegments = 100000;
};

/// One convex set of a swept volume: `polytope` swept from X_W0 to X_W1, grown by `margin`.
struct SweptPiece {
  const ConvexPolytope* polytope = nullptr;  ///< borrowed from the robot / held body
  BoundingSphere sphere;                     ///< of the polytope, its own frame
  Pose X_W0 = Pose::Identity();
  Pose X_W1 = Pose::Identity();
  double margin = 0.0;  ///< certified chord-deviation bound of this piece (m)
  int link = -1;        ///< robot link, or -1 for a held object
  double s0 = 0.0;      ///< path parameter at X_W0: segment index + fraction along it
  double s1 = 0.0;      ///< path parameter at X_W1
  Aabb box;             ///< world box of the piece including its margin

  ConvexShape shape() const { return MakeSweptShape(*polytope, X_W0, X_W1, margin); }
};

/// A bounding swept volume: the union of its pieces. Borrows the robot's (and held
/// objects') polytopes: they must outlive it.
struct SweptVolume {
  std::vector<SweptPiece> pieces;
  Aabb bounds;
  double epsilon = 0.0;
  std::size_t size() const { return pieces.size(); }
};

/// Some pieces of a swept volume, by their index in its `pieces`, and the bounds of those
/// pieces: a subset that shares the volume's pieces instead of copying them (a piece is a
/// few hundred bytes, an index four).
struct SweptSubset {
  std::vector<std::uint32_t> indices;
  Aabb bounds;
  std::size_t size() const { return indices.size(); }
  /// Adds `swept.pieces[i]`.
  void Add(const SweptVolume& swept, std::uint32_t i) {
    indices.push_back(i);
    bounds.Extend(swept.pieces[i].box);
  }
};

/// The swept volume of `robot` placed at X_WB moving along `path` (≥ 1 configuration; one
/// configuration gives the static robot). Throws kaboum::InvalidArgument on a bad ε or a
/// configuration of the wrong size, LimitExceeded past options.max_subsegments.
/// Complexity O(pieces · |Q| / sqrt(ε)).
SweptVolume ComputeSweptVolume(const BoundedRobot& robot, const Pose& X_WB,
                               const std::vector<Eigen::VectorXd>& path,
                               const SweptVolumeOptions& options = {},
                               const std::vector<HeldObject>& held = {});

/// (2) Whether the swept volume comes within `options.margin` of any scene body.
bool SweptCollides(const SweptVolume& swept, const BoundedScene& scene,
                   const PredicateOptions& options = {});

/// (2) Whether the swept volume collides with one placed body.
bool SweptCollides(const SweptVolume& swept, const BoundedBody& body, const Pose& X_WO,
                   const PredicateOptions& options = {});

/// (2) over the pieces of `swept` that `subset` selects.
bool SweptCollides(const SweptVolume& swept, const SweptSubset& subset, const BoundedScene& scene,
                   const PredicateOptions& options = {});

/// (2) over the pieces of `swept` that `subset` selects, against one placed body.
bool SweptCollides(const SweptVolume& swept, const SweptSubset& subset, const BoundedBody& body,
                   const Pose& X_WO, const PredicateOptions& options = {});

/// (3) Whether two swept volumes intersect (time-agnostic, as in the paper).
bool SweptCollides(const SweptVolume& a, const SweptVolume& b,
                   const PredicateOptions& options = {});

}  // namespace kaboum::geometry
