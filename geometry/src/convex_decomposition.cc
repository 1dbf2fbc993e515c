#include "kaboum/geometry/convex_decomposition.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/hausdorff_certificate.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_winding.h"
#include "mesh_internal.h"

namespace kaboum::geometry {
namespace {

struct Box {
  Eigen::Vector3d lo, hi;
};

struct Piece {
  Box box;
  std::vector<Eigen::Vector3d> points;
  ConvexPolytope hull;
  bool over_budget = false;
  bool alive = true;
};

// Sutherland–Hodgman: triangle ∩ box, appended to `out` (the polygon's vertices).
void ClipTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  const Box& box, std::vector<Eigen::Vector3d>& out) {
  std::vector<Eigen::Vector3d> poly = {a, b, c};
  std::vector<Eigen::Vector3d> next;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const double bound = side == 0 ? box.lo[axis] : box.hi[axis];
      auto inside = [&](const Eigen::Vector3d& p) {
        return side == 0 ? p[axis] >= bound : p[axis] <= bound;
      };
      next.clear();
      for (std::size_t i = 0; i < poly.size(); ++i) {
        const Eigen::Vector3d& p = poly[i];
        const Eigen::Vector3d& q = poly[(i + 1) % poly.size()];
        const bool pin = inside(p);
        const bool qin = inside(q);
        if (pin) next.push_back(p);
        if (pin != qin) {
          const double t = (bound - p[axis]) / (q[axis] - p[axis]);
          Eigen::Vector3d x = p + t * (q - p);
          x[axis] = bound;  // exactly on the plane
          next.push_back(x);
        }
      }
      poly.swap(next);
      if (poly.empty()) return;
    }
  }
  out.insert(out.end(), poly.begin(), poly.end());
}

// Sutherland–Hodgman: triangle ∩ {x : n·x + d ≤ 0 for every plane (n, d)}, appended to
// `out` (the polygon's vertices).
void ClipTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  const std::vector<Eigen::Vector4d>& planes, std::vector<Eigen::Vector3d>& out) {
  std::vector<Eigen::Vector3d> poly = {a, b, c};
  std::vector<Eigen::Vector3d> next;
  for (const auto& plane : planes) {
    const Eigen::Vector3d n = plane.head<3>();
    next.clear();
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector3d& p = poly[i];
      const Eigen::Vector3d& q = poly[(i + 1) % poly.size()];
      const double sp = n.dot(p) + plane[3];
      const double sq = n.dot(q) + plane[3];
      if (sp <= 0.0) next.push_back(p);
      if ((sp <= 0.0) != (sq <= 0.0)) next.push_back(p + (sp / (sp - sq)) * (q - p));
    }
    poly.swap(next);
    if (poly.empty()) return;
  }
  out.insert(out.end(), poly.begin(), poly.end());
}

ConvexPolytope ReduceHull(const ConvexPolytope& hull, double eps3);

class Decomposer {
 public:
  // `surface_only`: no point counts as inside, the pieces enclose the surface only.
  Decomposer(const TriangleMesh& bounding, const DecompositionOptions& options, double eps2,
             bool surface_only = false)
      : mesh_(bounding),
        query_(bounding),
        winding_(bounding),
        options_(options),
        eps2_(eps2),
        surface_only_(surface_only) {
    Eigen::Vector3d lo;
    Eigen::Vector3d hi;
    internal::Bounds(mesh_.vertices, &lo, &hi);
    diag_ = (hi - lo).norm();
    const Eigen::Vector3d pad = Eigen::Vector3d::Constant(1e-6 * diag_);
    root_ = {lo - pad, hi + pad};
  }

  std::vector<Piece> Run(DecompositionStats* stats) {
    std::vector<std::uint32_t> all(mesh_.triangles.size());
    for (std::uint32_t t = 0; t < all.size(); ++t) all[t] = t;
    Split(root_, all, 0);
    stats->pieces_before_merge = pieces_.size();
    if (options_.merge) Merge(eps2_, /*touching_only=*/true);
    return TakeAlive();
  }

  // Targeted repair of one piece P whose certified bound exceeds ε (this decomposer is
  // built on the input M itself). P is first trimmed to the hull of M ∩ P; a trimmed piece
  // still over ε is cut in two by a plane through its witness (across the longest axis of
  // its region, kept away from the region's ends) and both halves are trimmed again, until
  // every piece is within ε or `max_depth` cuts are spent. A piece is judged by its bound
  // among the pieces of `context` near it and its sibling parts (surface inside them is
  // not on the union's boundary); the caller certifies the whole result again. Enclosure:
  // the region starts as P enlarged by `pad` and each cut gives both halves `pad` beyond
  // the plane, so the regions cover P; a region's hull of clipped triangles and inside
  // region vertices encloses M ∩ region (the argument of the box pieces, with the region's
  // facets and edges for the box's), and M outside P is covered by the other pieces.
  std::vector<ConvexPolytope> Refine(const ConvexPolytope& piece, const ConvexSet& context,
                                     const HausdorffCertifier& certifier,
                                     const CertifyOptions& certify, double eps, double reduce,
                                     int max_depth) {
    fast_corners_ = true;
    const double pad = 1e-9 * diag_;
    std::vector<Eigen::Vector3d> grown;
    for (const auto& v : piece.vertices) {
      for (int k = 0; k < 8; ++k) {
        grown.push_back(
            v + Eigen::Vector3d(k & 1 ? pad : -pad, k & 2 ? pad : -pad, k & 4 ? pad : -pad));
      }
    }
    Part root;
    root.region = Hull(grown);
    root.depth = max_depth;
    Box box;
    internal::Bounds(root.region.vertices, &box.lo, &box.hi);
    ConvexSet near;  // the context pieces whose boxes meet P's
    for (const auto& other : context) {
      Box other_box;
      internal::Bounds(other.vertices, &other_box.lo, &other_box.hi);
      if (Touch(box, other_box, pad)) near.push_back(other);
    }
    std::vector<std::uint32_t> tris;
    for (std::uint32_t t = 0; t < mesh_.triangles.size(); ++t) {
      if (Overlaps(t, box)) tris.push_back(t);
    }
    std::vector<Part> parts;
    if (Trim(root, tris)) parts.push_back(std::move(root));
    std::vector<ConvexPolytope> out;
    // The bound of `hull`'s part of the boundary of its union with `near`, the accepted
    // pieces and the open parts, and where it is attained. Only `hull`'s surface is bounded
    // (the other pieces only cover it), and only whether it is within ε is decided: a bound
    // tightened below ε buys nothing here. Candidate cuts are ranked at a coarser tolerance.
    CertifyOptions rank = certify;
    CertifyOptions rank_decide = certify;
    rank_decide.decide = true;
    CertifyOptions decide = certify;
    decide.decide = true;
    auto bound = [&](const ConvexPolytope& hull) {
      ConvexSet set = near;
      set.insert(set.end(), out.begin(), out.end());
      for (const auto& other : parts) set.push_back(other.hull);
      set.push_back(hull);
      decide.bounded.assign(set.size(), false);
      decide.bounded.back() = true;
      const HausdorffCertificate c = certifier.Certify(set, decide);
      return std::make_pair(c.piece_bounds.back(), c.witness);
    };
    while (!parts.empty()) {
      Part part = std::move(parts.back());
      parts.pop_back();
      const auto judged = bound(part.hull);
      const double error = judged.first;
      const Eigen::Vector3d witness = judged.second;
      if (error <= eps || part.depth <= 0) {
        // Fewer vertices where the bound leaves room: a reduced hull encloses the trimmed
        // one and is kept when it is within ε too (the larger reduction first).
        const double room = eps - error;
        for (double r : {reduce, 0.5 * room}) {
          if (!(r > 0.0) || r > reduce || part.hull.num_vertices() <= 8) continue;
          ConvexPolytope reduced = ReduceHull(part.hull, r);
          if (reduced.num_vertices() < part.hull.num_vertices() && bound(reduced).first <= eps) {
            part.hull = std::move(reduced);
            break;
          }
        }
        out.push_back(std::move(part.hull));
        continue;
      }
      // The cut through the witness: the one whose parts have the fewest over ε, then the
      // smallest larger bound, among the cuts that leave the witness outside every part. A
      // part that keeps the witness keeps it on the union's boundary (the parts lie in the
      // part's hull, and the witness is not in `near`): it stays over ε, and cutting it
      // again there only peels slivers off it. Such a point is, e.g., the middle of a
      // hole's mouth, which both halves of any one plane through it still span: then two
      // planes through it, across two axes, cut the part in four. Only when no cut leaves
      // the witness out are the one-plane cuts ranked as they are.
      // Ranked to a tenth of the part's own excess: far over ε, a tight bound of each
      // part costs many evaluations and changes no choice.
      rank.tolerance = std::max(10.0 * certify.tolerance, 0.1 * error);
      rank_decide.tolerance = certify.tolerance;
      auto score_of = [&](const std::vector<Part>& cut) {
        std::pair<int, double> score{0, 0.0};
        for (std::size_t k = 0; k < cut.size(); ++k) {
          // The part, covered by its siblings (an empty polytope when there is none).
          ConvexSet set;
          for (std::size_t j = 0; j < cut.size(); ++j) {
            if (j != k) set.push_back(cut[j].hull);
          }
          if (set.empty()) set.emplace_back();
          set.push_back(cut[k].hull);
          rank.bounded.assign(set.size(), false);
          rank.bounded.back() = true;
          rank_decide.bounded = rank.bounded;
          // Whether the part is within ε is decided; only a part over it is measured.
          double e = certifier.Certify(set, rank_decide).piece_bounds.back();
          if (e > eps) e = certifier.Certify(set, rank).piece_bounds.back();
          score.first += e > eps ? 1 : 0;
          score.second = std::max(score.second, e);
        }
        return score;
      };
      auto keeps_witness = [&](const std::vector<Part>& cut) {
        for (const auto& cut_part : cut) {
          double outside = -std::numeric_limits<double>::infinity();
          for (const auto& plane : cut_part.hull.planes) {
            outside = std::max(outside, plane.head<3>().dot(witness) + plane[3]);
          }
          if (outside <= certify.tolerance) return true;
        }
        return false;
      };
      std::vector<std::vector<Part>> single;
      for (int axis = 0; axis < 3; ++axis) {
        single.push_back(CutPart(part, axis, witness[axis], pad));
      }
      std::vector<std::vector<Part>> candidates;
      for (const auto& cut : single) {
        if (!cut.empty() && !keeps_witness(cut)) candidates.push_back(cut);
      }
      if (candidates.empty()) {
        for (int a = 0; a < 3; ++a) {
          for (int b = a + 1; b < 3; ++b) {
            std::vector<Part> quarters;
            for (const auto& half : single[a]) {
              for (auto& quarter : CutPart(half, b, witness[b], pad)) {
                quarters.push_back(std::move(quarter));
              }
            }
            if (!quarters.empty() && !keeps_witness(quarters)) {
              candidates.push_back(std::move(quarters));
            }
          }
        }
      }
      if (candidates.empty()) candidates = std::move(single);
      std::vector<Part> best;
      std::pair<int, double> best_score{std::numeric_limits<int>::max(), 0.0};
      for (auto& cut : candidates) {
        if (cut.empty()) continue;
        const std::pair<int, double> score = score_of(cut);
        if (score >= best_score) continue;
        best_score = score;
        best = std::move(cut);
      }
      if (best.empty()) {
        out.push_back(std::move(part.hull));  // no cut keeps any of M: it stays as it is
        continue;
      }
      for (auto& cut_part : best) parts.push_back(std::move(cut_part));
    }
    return out;
  }

  // Step (4): greedy merging of any two reduced hulls while the merged hull stays within
  // `budget` of B's solid (the merged hull is kept as it is: no budget is left to reduce it).
  // Beyond kAllPairs pieces only pieces whose boxes are within `budget` of each other are
  // paired: every pair costs a hull up front, and the thin slabs of an open surface come
  // in thousands.
  std::vector<Piece> MergeReduced(const ConvexSet& hulls, double budget) {
    pieces_.clear();
    for (const auto& hull : hulls) {
      Piece piece;
      piece.hull = hull;
      piece.points = hull.vertices;
      internal::Bounds(hull.vertices, &piece.box.lo, &piece.box.hi);
      pieces_.push_back(std::move(piece));
    }
    constexpr std::size_t kAllPairs = 64;
    Merge(budget, /*touching_only=*/pieces_.size() > kAllPairs, budget);
    return TakeAlive();
  }

 private:
  std::vector<Piece> TakeAlive() {
    std::vector<Piece> out;
    for (auto& p : pieces_) {
      if (p.alive) out.push_back(std::move(p));
    }
    pieces_.clear();
    return out;
  }

  ConvexPolytope Hull(std::vector<Eigen::Vector3d>& points) const {
    try {
      return ComputeConvexHull(points);
    } catch (const InvalidArgument&) {
      // Fewer than 4, collinear or coincident points (a sliver of surface in a corner of a
      // box, a needle): wrap each point in a tiny cube of side 1e-9·diag, which still
      // encloses them; 100 and 10,000 times larger when Qhull still finds that too thin.
      std::vector<Eigen::Vector3d> padded;
      for (double h = 0.5e-9 * diag_;; h *= 100.0) {
        padded.clear();
        for (const auto& p : points) {
          for (int k = 0; k < 8; ++k) {
            padded.push_back(p + Eigen::Vector3d(k & 1 ? h : -h, k & 2 ? h : -h, k & 4 ? h : -h));
          }
        }
        try {
          ConvexPolytope hull = ComputeConvexHull(padded);
          points = padded;
          return hull;
        } catch (const InvalidArgument&) {
          if (h > 1e-6 * diag_) throw;
        }
      }
    }
  }

  // Largest distance (sampled) from the hull's surface to the bounding mesh's solid;
  // `where` receives the worst sample. Samples within eps2 of the surface need no
  // inside test; far samples are classified by FastWindingNumber::Inside (exact ray counts
  // on a closed B, else the hierarchical winding number; this is
  // a sampled precision estimate, not part of the enclosure argument, and far from the
  // surface w is an integer, well away from ½). With `stop_above`, returns as soon as one
  // sample exceeds it (enough to reject a merge).
  double HullError(const ConvexPolytope& hull, Eigen::Vector3d* where = nullptr,
                   double stop_above = std::numeric_limits<double>::infinity(),
                   double ignore_below = -1.0) const {
    if (ignore_below < 0.0) ignore_below = eps2_;
    const TriangleMesh surface = ConvexToMesh(hull);
    const auto samples = SampleSurface(surface, options_.samples_per_piece, 7);
    double worst = 0.0;
    for (const auto& s : samples) {
      if (query_.WithinDistance(s, std::max(ignore_below, worst))) continue;
      const double d = query_.Distance(s);
      if (!surface_only_ && winding_.Inside(s)) continue;
      worst = d;
      if (where != nullptr) *where = s;
      if (worst > stop_above) break;
    }
    return worst;
  }

  // A box corner is shared by up to 8 boxes (a cut copies its coordinate into both halves,
  // so shared corners are equal bit for bit) and the exact winding number costs
  // O(triangles of B): each corner is classified once.
  bool CornerInside(const Eigen::Vector3d& corner) {
    const std::array<double, 3> key = {corner.x(), corner.y(), corner.z()};
    if (surface_only_) return false;
    const auto found = corner_inside_.find(key);
    if (found != corner_inside_.end()) return found->second;
    bool inside = false;
    bool exact = false;
    if (!winding_.closed()) {
      // An open mesh has no inside: its winding number varies continuously and is ≈ ½ on
      // both sides of a sheet, so a corner next to a sheet or bowl taken as inside makes a
      // thick piece far from the surface, split without end. Only corners deep in a nearly
      // closed body (w ≥ 0.9, e.g. inside a link with a small hole) are kept.
      inside = WindingNumber(mesh_, corner) >= 0.9;
      exact = true;
    } else if (fast_corners_) {
      inside = winding_.Inside(corner, &exact);
    }
    if (!exact) inside = InsideMesh(mesh_, corner);
    corner_inside_.emplace(key, inside);
    return inside;
  }

  void Split(const Box& box, const std::vector<std::uint32_t>& tris, int depth) {
    if (tris.empty()) {
      // No surface in this box: it is entirely inside or outside the solid. Inside boxes
      // must be covered too (thick bodies). Any corner is on the same side as the centre
      // (no triangle touches the box), and corners are cached.
      if (!CornerInside(box.lo)) return;
    }
    Piece piece;
    piece.box = box;
    for (auto t : tris) {
      const auto& tri = mesh_.triangles[t];
      ClipTriangle(mesh_.vertices[tri[0]], mesh_.vertices[tri[1]], mesh_.vertices[tri[2]], box,
                   piece.points);
    }
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner(k & 1 ? box.hi.x() : box.lo.x(), k & 2 ? box.hi.y() : box.lo.y(),
                                   k & 4 ? box.hi.z() : box.lo.z());
      if (CornerInside(corner)) piece.points.push_back(corner);
    }
    if (piece.points.empty()) return;
    piece.hull = Hull(piece.points);
    // The hull is all that matters from here on (merging re-hulls point sets): keeping
    // only its vertices makes every later hull much cheaper and changes no hull.
    piece.points = piece.hull.vertices;
    Eigen::Vector3d worst_at = 0.5 * (box.lo + box.hi);
    const double error = HullError(piece.hull, &worst_at);
    if (error <= eps2_ || depth >= options_.max_depth) {
      piece.over_budget = error > eps2_;
      pieces_.push_back(std::move(piece));
      return;
    }
    int axis = 0;
    (box.hi - box.lo).maxCoeff(&axis);
    // Cut through the worst concavity (the deepest point under the hull's lid), kept
    // away from the box faces so every split makes progress.
    const double extent = box.hi[axis] - box.lo[axis];
    const double mid =
        std::clamp(worst_at[axis], box.lo[axis] + 0.25 * extent, box.hi[axis] - 0.25 * extent);
    Box left = box;
    Box right = box;
    left.hi[axis] = mid;
    right.lo[axis] = mid;
    std::vector<std::uint32_t> lt;
    std::vector<std::uint32_t> rt;
    for (auto t : tris) {
      double tmin = std::numeric_limits<double>::infinity();
      double tmax = -tmin;
      for (auto v : mesh_.triangles[t]) {
        tmin = std::min(tmin, mesh_.vertices[v][axis]);
        tmax = std::max(tmax, mesh_.vertices[v][axis]);
      }
      if (tmin <= mid) lt.push_back(t);
      if (tmax >= mid) rt.push_back(t);
    }
    Split(left, lt, depth + 1);
    Split(right, rt, depth + 1);
  }

  // Whether triangle t's bounding box meets `box`.
  bool Overlaps(std::uint32_t t, const Box& box) const {
    Eigen::Vector3d lo = mesh_.vertices[mesh_.triangles[t][0]];
    Eigen::Vector3d hi = lo;
    for (auto v : mesh_.triangles[t]) {
      lo = lo.cwiseMin(mesh_.vertices[v]);
      hi = hi.cwiseMax(mesh_.vertices[v]);
    }
    return (lo.array() <= box.hi.array()).all() && (hi.array() >= box.lo.array()).all();
  }

  // `region` ∩ {n·x + d ≤ 0}: its vertices on that side and its edges' crossings of the
  // plane, hulled (empty when nothing of the region is on that side).
  std::optional<ConvexPolytope> Cut(const ConvexPolytope& region, const Eigen::Vector4d& plane) {
    const Eigen::Vector3d n = plane.head<3>();
    std::vector<Eigen::Vector3d> points;
    for (const auto& v : region.vertices) {
      if (n.dot(v) + plane[3] <= 0.0) points.push_back(v);
    }
    if (points.empty()) return std::nullopt;
    for (const auto& face : region.faces) {
      for (std::size_t k = 0; k < face.size(); ++k) {
        const Eigen::Vector3d& p = region.vertices[face[k]];
        const Eigen::Vector3d& q = region.vertices[face[(k + 1) % face.size()]];
        const double sp = n.dot(p) + plane[3];
        const double sq = n.dot(q) + plane[3];
        if ((sp <= 0.0) != (sq <= 0.0)) points.push_back(p + (sp / (sp - sq)) * (q - p));
      }
    }
    return Hull(points);
  }

  // A region of Refine, its input triangles and its trimmed hull.
  struct Part {
    ConvexPolytope region;
    std::vector<std::uint32_t> tris;
    ConvexPolytope hull;
    int depth = 0;
  };

  // `part` cut across `axis` at `at` (kept within the middle 80 % of its region's extent
  // so every cut makes progress), both halves `pad` beyond the plane, trimmed; halves
  // without any of M are left out.
  std::vector<Part> CutPart(const Part& part, int axis, double at, double pad) {
    Box box;
    internal::Bounds(part.region.vertices, &box.lo, &box.hi);
    const double extent = box.hi[axis] - box.lo[axis];
    const double mid = std::clamp(at, box.lo[axis] + 0.1 * extent, box.hi[axis] - 0.1 * extent);
    Eigen::Vector4d below = Eigen::Vector4d::Zero();
    below[axis] = 1.0;
    below[3] = -(mid + pad);
    Eigen::Vector4d above = Eigen::Vector4d::Zero();
    above[axis] = -1.0;
    above[3] = mid - pad;
    std::vector<Part> halves;
    for (const auto& plane : {below, above}) {
      std::optional<ConvexPolytope> region = Cut(part.region, plane);
      if (!region) continue;
      Part half;
      half.region = std::move(*region);
      half.depth = part.depth - 1;
      Box half_box;
      internal::Bounds(half.region.vertices, &half_box.lo, &half_box.hi);
      std::vector<std::uint32_t> tris;
      for (auto t : part.tris) {
        if (Overlaps(t, half_box)) tris.push_back(t);
      }
      if (Trim(half, std::move(tris))) halves.push_back(std::move(half));
    }
    return halves;
  }

  // part.hull = the hull of M's triangles clipped to part.region and (closed M) the
  // region's vertices inside M; false when M ∩ region is empty (no surface, no vertex
  // inside).
  bool Trim(Part& part, std::vector<std::uint32_t> tris) {
    std::vector<Eigen::Vector3d> points;
    for (auto t : tris) {
      const auto& tri = mesh_.triangles[t];
      ClipTriangle(mesh_.vertices[tri[0]], mesh_.vertices[tri[1]], mesh_.vertices[tri[2]],
                   part.region.planes, points);
    }
    // An open input has no inside (its surface is what is measured and enclosed): its
    // parts are slabs along the surface. Filling them where w ≥ 0.9 would make parts far
    // from the surface that only more cuts, without end, bring within ε.
    if (winding_.closed()) {
      for (const auto& v : part.region.vertices) {
        if (CornerInside(v)) points.push_back(v);
      }
    }
    if (points.empty()) return false;
    part.hull = Hull(points);
    part.tris = std::move(tris);
    return true;
  }

  static bool Touch(const Box& a, const Box& b, double tol) {
    for (int k = 0; k < 3; ++k) {
      if (a.lo[k] > b.hi[k] + tol || b.lo[k] > a.hi[k] + tol) return false;
    }
    return true;
  }

  static double Volume(const ConvexPolytope& hull) {
    if (hull.vertices.empty()) return 0.0;
    const Eigen::Vector3d c = hull.vertices.front();
    double v = 0.0;
    for (const auto& face : hull.faces) {
      for (std::size_t k = 1; k + 1 < face.size(); ++k) {
        v += (hull.vertices[face[0]] - c)
                 .dot((hull.vertices[face[k]] - c).cross(hull.vertices[face[k + 1]] - c));
      }
    }
    return v / 6.0;
  }

  // Greedy: merge the pair (with `touching_only`, of pieces whose boxes are within `gap`)
  // with the smallest added hull volume whose merged hull is within `budget`. The sampled
  // error is
  // what costs (~2/3 of a pair's evaluation), and only the cheapest pair whose error is
  // within budget is ever merged, so pairs wait in a heap ordered by cost and their error
  // is sampled only when they reach the top: a pair over budget is dropped (its pieces
  // have not changed since it was queued, so neither has its error), a pair within it is
  // the one the exhaustive greedy would pick. Pairs of a piece that changed are stale
  // (version counters) and the merged piece is queued again against every other piece.
  // A queued pair keeps its hull (the merge needs it; a hull is ~1/4 of a merge check).
  void Merge(double budget, bool touching_only, double gap = 0.0) {
    struct Candidate {
      double cost;
      std::size_t i, j;  // i < j
      std::uint64_t version_i, version_j;
      ConvexPolytope hull;  // of the two pieces' points, kept for the merge
      // Min-heap on (cost, i, j): ties go to the lowest pair, like the first minimum in
      // index order.
      bool operator<(const Candidate& o) const {
        if (cost != o.cost) return cost > o.cost;
        return i != o.i ? i > o.i : j > o.j;
      }
    };
    std::vector<std::uint64_t> version(pieces_.size(), 0);
    // A binary heap in a vector (std::push_heap/pop_heap with Candidate::operator<), so
    // stale pairs, which hold their hulls, can be dropped when they pile up.
    std::vector<Candidate> heap;
    std::size_t compact_above = 1024;
    auto stale = [&](const Candidate& c) {
      return !pieces_[c.i].alive || !pieces_[c.j].alive || version[c.i] != c.version_i ||
             version[c.j] != c.version_j;
    };
    const double tol = 1e-9 * diag_;
    auto merged_points = [&](std::size_t i, std::size_t j) {
      std::vector<Eigen::Vector3d> pts = pieces_[i].points;
      pts.insert(pts.end(), pieces_[j].points.begin(), pieces_[j].points.end());
      return pts;
    };
    auto queue = [&](std::size_t i, std::size_t j) {
      if (touching_only && !Touch(pieces_[i].box, pieces_[j].box, tol + gap)) return;
      std::vector<Eigen::Vector3d> pts = merged_points(i, j);
      ConvexPolytope hull = Hull(pts);
      const double cost = Volume(hull) - Volume(pieces_[i].hull) - Volume(pieces_[j].hull);
      heap.push_back({cost, i, j, version[i], version[j], std::move(hull)});
      std::push_heap(heap.begin(), heap.end());
    };
    for (std::size_t i = 0; i < pieces_.size(); ++i) {
      for (std::size_t j = i + 1; j < pieces_.size(); ++j) queue(i, j);
    }
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end());
      Candidate c = std::move(heap.back());
      heap.pop_back();
      if (stale(c)) continue;
      const std::size_t i = c.i;
      const std::size_t j = c.j;
      ConvexPolytope hull = std::move(c.hull);
      if (HullError(hull, nullptr, budget, budget) > budget) continue;
      Piece& a = pieces_[i];
      Piece& b = pieces_[j];
      a.box.lo = a.box.lo.cwiseMin(b.box.lo);
      a.box.hi = a.box.hi.cwiseMax(b.box.hi);
      a.hull = std::move(hull);
      // Keep only hull vertices as the piece's points (the hull is what matters now).
      a.points = a.hull.vertices;
      a.over_budget = a.over_budget || b.over_budget;
      b.alive = false;
      ++version[i];
      for (std::size_t k = 0; k < pieces_.size(); ++k) {
        if (k == i || !pieces_[k].alive) continue;
        queue(std::min(i, k), std::max(i, k));
      }
      if (heap.size() > compact_above) {
        heap.erase(std::remove_if(heap.begin(), heap.end(), stale), heap.end());
        std::make_heap(heap.begin(), heap.end());
        compact_above = std::max<std::size_t>(1024, 2 * heap.size());
      }
    }
  }

  const TriangleMesh& mesh_;
  MeshDistanceQuery query_;
  FastWindingNumber winding_;
  DecompositionOptions options_;
  double eps2_;
  double diag_ = 0;
  Box root_;
  std::vector<Piece> pieces_;
  std::map<std::array<double, 3>, bool> corner_inside_;
  bool fast_corners_ = false;  // classify corners by exact ray counts where they are exact
  bool surface_only_ = false;  // no box corner counts as inside
};

// The half-diagonal of the bounding box of the largest connected set of the input's open
// edges (edges not used equally often in each direction: the rims of holes, non-manifold
// and inconsistently oriented edges); 0 for a 2-cycle.
double LargestOpening(const TriangleMesh& mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> count;  // (a < b) → #(a→b) − #(b→a)
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k];
      const std::uint32_t b = t[(k + 1) % 3];
      if (a == b) continue;
      count[{std::min(a, b), std::max(a, b)}] += a < b ? 1 : -1;
    }
  }
  std::vector<std::uint32_t> parent(mesh.vertices.size());
  for (std::uint32_t v = 0; v < parent.size(); ++v) parent[v] = v;
  auto root = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  std::vector<bool> open(mesh.vertices.size(), false);
  for (const auto& [edge, c] : count) {
    if (c == 0) continue;
    open[edge.first] = open[edge.second] = true;
    parent[root(edge.first)] = root(edge.second);
  }
  std::map<std::uint32_t, std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes;
  for (std::uint32_t v = 0; v < open.size(); ++v) {
    if (!open[v]) continue;
    auto [it, fresh] = boxes.try_emplace(root(v), mesh.vertices[v], mesh.vertices[v]);
    if (!fresh) {
      it->second.first = it->second.first.cwiseMin(mesh.vertices[v]);
      it->second.second = it->second.second.cwiseMax(mesh.vertices[v]);
    }
  }
  double largest = 0.0;
  for (const auto& [r, box] : boxes)
    largest = std::max(largest, 0.5 * (box.second - box.first).norm());
  return largest;
}

// Step (3): fewer hull vertices, still enclosing the hull, within eps3 of it.
ConvexPolytope ReduceHull(const ConvexPolytope& hull, double eps3) {
  if (hull.num_vertices() <= 8) return hull;
  BoundingMeshOptions options;
  options.epsilon = eps3;
  options.max_normal_turn = M_PI;  // the result is re-hulled: fold-overs do not matter
  const TriangleMesh reduced = ComputeBoundingMesh(ConvexToMesh(hull), options);
  try {
    ConvexPolytope out = ComputeConvexHull(reduced.vertices);
    return out.num_vertices() < hull.num_vertices() ? out : hull;
  } catch (const InvalidArgument&) {
    return hull;
  }
}

// Certifies `pieces` against the input and repairs every piece whose certified bound
// exceeds ε where it is (Decomposer::Refine on the input itself, not on the bounding mesh,
// whose own distance to the input is part of the excess): the piece is trimmed to the
// input and, where that is not enough, cut through its witness; pieces within ε stay as
// they are. Removing a repaired piece uncovers surface only within its box: after each
// round only the new pieces and the kept pieces whose boxes meet a repaired one's are
// certified again. The others keep their bounds: only new pieces (numbered after them) can
// meet them, and those only cover more of their surface.
// `rounds`: repair rounds at most (0: certify only).
void Certify(const TriangleMesh& mesh, const DecompositionOptions& options, ConvexSet& pieces,
             DecompositionStats* stats, int rounds) {
  const bool surface_only = stats->surface_only;
  const double cpu_start = internal::ThreadCpuSeconds();
  const double eps = options.epsilon;
  const HausdorffCertifier certifier(mesh);
  CertifyOptions certify;
  certify.tolerance = options.certify_tolerance * eps;
  certify.budget = eps;
  HausdorffCertificate c = certifier.Certify(pieces, certify);
  if (c.certified_hausdorff > eps) {
    // A bound just over ε may be the tolerance's: judge again, and repair, at a tenth of it.
    certify.tolerance *= 0.1;
    c = certifier.Certify(pieces, certify);
  }
  std::vector<double> bounds = c.piece_bounds;
  auto worst = [&] {
    return bounds.empty() ? 0.0 : *std::max_element(bounds.begin(), bounds.end());
  };
  std::unique_ptr<Decomposer> from_input;
  const double reduce = (1.0 - options.simplify_share - options.concavity_share) * eps;
  // Above the certifier's plane tolerance (1e-9 of the pieces' diagonal).
  const double pad = 1e-6 * BoundingBoxDiagonal(mesh);
  for (int round = 0; round < rounds && worst() > eps; ++round) {
    if (!from_input) from_input = std::make_unique<Decomposer>(mesh, options, eps, surface_only);
    ConvexSet next;
    std::vector<double> next_bounds;
    std::vector<std::size_t> over;
    std::size_t witness_at = std::numeric_limits<std::size_t>::max();
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      if (bounds[i] <= eps) {
        if (i == c.witness_piece) witness_at = next.size();
        next.push_back(std::move(pieces[i]));
        next_bounds.push_back(bounds[i]);
      } else {
        over.push_back(i);
      }
    }
    const std::size_t kept = next.size();
    std::vector<Eigen::Vector3d> repaired_lo;
    std::vector<Eigen::Vector3d> repaired_hi;
    for (std::size_t k = 0; k < over.size(); ++k) {
      const std::size_t i = over[k];
      ++stats->repaired_pieces;
      Eigen::Vector3d lo;
      Eigen::Vector3d hi;
      internal::Bounds(pieces[i].vertices, &lo, &hi);
      repaired_lo.push_back(lo);
      repaired_hi.push_back(hi);
      for (auto& piece : from_input->Refine(pieces[i], next, certifier, certify, eps, reduce,
                                            options.max_depth)) {
        next.push_back(std::move(piece));
      }
      if (options.progress) {
        RepairProgress progress;
        progress.round = round + 1;
        progress.repaired = k + 1;
        progress.over = over.size();
        progress.pieces = next.size() + (over.size() - k - 1);
        progress.seconds = internal::ThreadCpuSeconds() - cpu_start;
        options.progress(progress);
      }
    }
    pieces = std::move(next);
    next_bounds.resize(pieces.size(), 0.0);
    ++stats->repair_rounds;
    // Certify the new pieces and the kept ones near a repaired piece.
    CertifyOptions again = certify;
    again.bounded.assign(pieces.size(), false);
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      if (i >= kept) {
        again.bounded[i] = true;
        continue;
      }
      Eigen::Vector3d lo;
      Eigen::Vector3d hi;
      internal::Bounds(pieces[i].vertices, &lo, &hi);
      for (std::size_t k = 0; k < repaired_lo.size() && !again.bounded[i]; ++k) {
        again.bounded[i] = ((lo - repaired_hi[k]).array() <= pad).all() &&
                           ((repaired_lo[k] - hi).array() <= pad).all();
      }
    }
    const HausdorffCertificate local = certifier.Certify(pieces, again);
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      if (again.bounded[i]) next_bounds[i] = local.piece_bounds[i];
    }
    bounds = std::move(next_bounds);
    // The witness: the new one where it is farther or the old one's piece was certified
    // again (or is gone).
    const bool old_valid = witness_at < pieces.size() && !again.bounded[witness_at];
    if (!old_valid || local.lower_bound >= c.lower_bound) {
      c.lower_bound = local.lower_bound;
      c.witness = local.witness;
      c.witness_piece = local.witness_piece;
    } else {
      c.witness_piece = witness_at;
    }
  }
  stats->certified_hausdorff = worst();
  stats->hausdorff_lower_bound = std::min(c.lower_bound, stats->certified_hausdorff);
  stats->witness = c.witness;
  stats->certified = stats->certified_hausdorff <= eps;
  stats->certify_seconds = internal::ThreadCpuSeconds() - cpu_start;
}

}  // namespace

ConvexSet ComputeBoundingConvexDecomposition(const TriangleMesh& mesh,
                                             const DecompositionOptions& options,
                                             DecompositionStats* stats) {
  if (!(options.epsilon > 0.0) || !std::isfinite(options.epsilon)) {
    throw InvalidArgument("ComputeBoundingConvexDecomposition: epsilon = " +
                          std::to_string(options.epsilon) + ", expected a finite value > 0 (m)");
  }
  if (!(options.simplify_share > 0.0) || !(options.concavity_share > 0.0) ||
      options.simplify_share + options.concavity_share >= 1.0) {
    throw InvalidArgument("ComputeBoundingConvexDecomposition: simplify_share = " +
                          std::to_string(options.simplify_share) +
                          ", concavity_share = " + std::to_string(options.concavity_share) +
                          ", expected both > 0 with a sum < 1");
  }
  if (options.repair_rounds < 0 || !(options.certify_tolerance > 0.0) ||
      !(options.certify_tolerance < 1.0)) {
    throw InvalidArgument("ComputeBoundingConvexDecomposition: repair_rounds = " +
                          std::to_string(options.repair_rounds) +
                          ", certify_tolerance = " + std::to_string(options.certify_tolerance) +
                          ", expected repair_rounds >= 0 and certify_tolerance in (0, 1)");
  }
  if (mesh.triangles.empty()) {
    throw InvalidArgument("ComputeBoundingConvexDecomposition: the mesh has no triangles");
  }
  const auto start = std::chrono::steady_clock::now();
  DecompositionStats local;
  if (stats == nullptr) stats = &local;
  *stats = DecompositionStats{};
  stats->input_vertices = mesh.num_vertices();
  stats->input_triangles = mesh.num_triangles();
  const double eps1 = options.simplify_share * options.epsilon;
  const double eps2 = options.concavity_share * options.epsilon;
  const double eps3 = options.epsilon - eps1 - eps2;
  BoundingMeshOptions simplify;
  simplify.epsilon = eps1;
  const TriangleMesh bounding = ComputeBoundingMesh(mesh, simplify);
  stats->bounding_mesh_vertices = bounding.num_vertices();
  stats->bounding_mesh_triangles = bounding.num_triangles();
  stats->largest_opening = LargestOpening(mesh);
  auto run = [&](bool surface_only, int rounds) {
    stats->surface_only = surface_only;
    // Slabs are cut from the input's own surface: the bounding mesh's surface moves off an
    // open input's (its solid, not its surface, holds the input), so slabs along it would
    // not enclose the input.
    Decomposer decomposer(surface_only ? mesh : bounding, options, eps2, surface_only);
    std::vector<Piece> pieces = decomposer.Run(stats);
    ConvexSet reduced;
    for (auto& piece : pieces) {
      if (piece.over_budget) ++stats->pieces_over_budget;
      reduced.push_back(ReduceHull(piece.hull, eps3));
    }
    stats->pieces_before_final_merge = reduced.size();
    ConvexSet out;
    if (options.merge && options.final_merge && reduced.size() > 1) {
      for (auto& piece : decomposer.MergeReduced(reduced, eps2 + eps3)) {
        out.push_back(std::move(piece.hull));
      }
    } else {
      out = std::move(reduced);
    }
    if (options.certify) Certify(mesh, options, out, stats, rounds);
    return out;
  };
  const bool opening = stats->largest_opening > 0.5 * options.epsilon;
  ConvexSet out = run(false, opening ? 0 : options.repair_rounds);
  // An open input is measured to its surface (it has no inside). Inside points of a nearly
  // closed body (w ≥ 0.9) make solid pieces; where a filled inside shows through an opening
  // wider than about ε it is farther than ε from the surface and repairs only cut it without
  // end. So an input with such an opening keeps its solid pieces only when they certify as
  // they are; else the whole input is decomposed again into pieces that enclose its surface
  // only, thin slabs along it, which certify (a slab of one triangle is within 0 of it). A
  // repaired slab uncovers the inner side of its neighbours, so they get 3× the rounds.
  if (options.certify && !stats->certified && opening) {
    DecompositionStats filled = *stats;
    *stats = DecompositionStats{};
    stats->input_vertices = filled.input_vertices;
    stats->input_triangles = filled.input_triangles;
    stats->bounding_mesh_vertices = filled.bounding_mesh_vertices;
    stats->bounding_mesh_triangles = filled.bounding_mesh_triangles;
    stats->largest_opening = filled.largest_opening;
    ConvexSet surface = run(true, 3 * options.repair_rounds);
    if (stats->certified || stats->certified_hausdorff < filled.certified_hausdorff) {
      out = std::move(surface);
    } else {
      *stats = filled;
    }
  }
  for (const auto& hull : out) stats->total_vertices += hull.num_vertices();
  stats->pieces = out.size();
  stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace kaboum::geometry
