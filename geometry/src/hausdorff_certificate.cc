#include "kaboum/geometry/hausdorff_certificate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "kaboum/common/error.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/convex_hull.h"
#include "mesh_internal.h"

namespace kaboum::geometry {

// The facets of an approximation: triangles with the piece they belong to and, for a
// union of pieces, the other pieces whose boxes they touch (the only ones that can cover
// part of them).
struct HausdorffCertifier::Facets {
  struct Facet {
    std::array<Eigen::Vector3d, 3> corners;
    std::uint32_t piece = 0;
    std::uint32_t first_cover = 0, cover_count = 0;  // range in covers
  };
  std::vector<Facet> facets;
  std::vector<std::uint32_t> covers;
  // Boundary points of each piece to seed the witness (the facets' corners).
  std::vector<std::vector<Eigen::Vector3d>> corners;
  const ConvexSet* pieces = nullptr;  // null for a bounding mesh
  double plane_tolerance = 0.0;       // the pieces' plane tolerance (1e-9 · their diagonal)
};

namespace {

// The largest plane value n·p + d of `piece` at `p` (≤ 0 inside).
double PlaneExcess(const ConvexPolytope& piece, const Eigen::Vector3d& p) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const auto& plane : piece.planes)
    worst = std::max(worst, plane.head<3>().dot(p) + plane.w());
  return worst;
}

struct Sub {
  std::array<Eigen::Vector3d, 3> corners;
  double upper;
  std::uint32_t facet;
  std::uint32_t near;  // an input triangle close to it (the closest to its centroid)
  bool operator<(const Sub& o) const { return upper < o.upper; }  // max-heap
};

}  // namespace

HausdorffCertifier::HausdorffCertifier(const TriangleMesh& input)
    : distance_(input), winding_(input) {
  if (input.triangles.empty()) {
    throw InvalidArgument("HausdorffCertifier: the input mesh has no triangles");
  }
  for (const auto& t : input.triangles) {
    for (auto v : t) {
      if (v >= input.vertices.size()) {
        throw InvalidArgument("HausdorffCertifier: vertex index " + std::to_string(v) +
                              " out of range (" + std::to_string(input.vertices.size()) +
                              " vertices)");
      }
    }
  }
  diagonal_ = BoundingBoxDiagonal(input);
  double largest = 0.0;
  for (const auto& v : input.vertices) largest = std::max(largest, v.cwiseAbs().maxCoeff());
  // Closest points are computed in double precision from coordinates of size `largest`:
  // a few hundred ulps of it cover every rounding of the distance and of the corner radii.
  slack_ = 1e-13 * (diagonal_ + largest);
}

double HausdorffCertifier::DistanceToSolid(const Eigen::Vector3d& point) const {
  const double d = distance_.Distance(point);
  if (!winding_.closed()) return d;
  bool exact = false;
  const bool inside = winding_.Inside(point, &exact);
  return inside && exact ? 0.0 : d;
}

HausdorffCertificate HausdorffCertifier::Certify(const ConvexSet& pieces,
                                                 const CertifyOptions& options) const {
  Facets f;
  f.pieces = &pieces;
  std::vector<Eigen::Vector3d> all;
  for (const auto& p : pieces) all.insert(all.end(), p.vertices.begin(), p.vertices.end());
  f.plane_tolerance = 1e-9 * BoundingBoxDiagonal(all);
  std::vector<Eigen::Vector3d> lo(pieces.size());
  std::vector<Eigen::Vector3d> hi(pieces.size());
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    internal::Bounds(pieces[i].vertices, &lo[i], &hi[i]);
  }
  if (!options.bounded.empty() && options.bounded.size() != pieces.size()) {
    throw InvalidArgument("HausdorffCertifier::Certify: " + std::to_string(options.bounded.size()) +
                          " bounded flags for " + std::to_string(pieces.size()) + " pieces");
  }
  f.corners.resize(pieces.size());
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    if (!options.bounded.empty() && !options.bounded[i]) continue;
    const TriangleMesh surface = pieces[i].faces.empty() && pieces[i].vertices.size() >= 4
                                     ? ConvexToMesh(ComputeConvexHull(pieces[i].vertices))
                                     : ConvexToMesh(pieces[i]);
    f.corners[i] = surface.vertices;
    for (const auto& t : surface.triangles) {
      Facets::Facet facet;
      facet.corners = {surface.vertices[t[0]], surface.vertices[t[1]], surface.vertices[t[2]]};
      facet.piece = static_cast<std::uint32_t>(i);
      Eigen::Vector3d flo = facet.corners[0].cwiseMin(facet.corners[1]).cwiseMin(facet.corners[2]);
      Eigen::Vector3d fhi = facet.corners[0].cwiseMax(facet.corners[1]).cwiseMax(facet.corners[2]);
      facet.first_cover = static_cast<std::uint32_t>(f.covers.size());
      for (std::size_t j = 0; j < pieces.size(); ++j) {
        if (j == i || pieces[j].planes.empty()) continue;
        if (((flo - hi[j]).array() > f.plane_tolerance).any() ||
            ((lo[j] - fhi).array() > f.plane_tolerance).any()) {
          continue;
        }
        f.covers.push_back(static_cast<std::uint32_t>(j));
      }
      facet.cover_count = static_cast<std::uint32_t>(f.covers.size()) - facet.first_cover;
      f.facets.push_back(facet);
    }
  }
  if (f.facets.empty() && !options.bounded.empty()) {
    HausdorffCertificate none;  // nothing bounded: no boundary to measure
    none.input_closed = winding_.closed();
    none.piece_bounds.assign(pieces.size(), 0.0);
    return none;
  }
  return Run(f, pieces.size(), options);
}

HausdorffCertificate HausdorffCertifier::Certify(const TriangleMesh& approximation,
                                                 const CertifyOptions& options) const {
  Facets f;
  f.corners.resize(1);
  for (const auto& t : approximation.triangles) {
    for (auto v : t) {
      if (v >= approximation.vertices.size()) {
        throw InvalidArgument("HausdorffCertifier::Certify: vertex index " + std::to_string(v) +
                              " out of range");
      }
    }
    Facets::Facet facet;
    facet.corners = {approximation.vertices[t[0]], approximation.vertices[t[1]],
                     approximation.vertices[t[2]]};
    f.facets.push_back(facet);
  }
  f.corners[0] = approximation.vertices;
  return Run(f, 1, options);
}

HausdorffCertificate HausdorffCertifier::Run(const Facets& f, std::size_t piece_count,
                                             const CertifyOptions& options) const {
  if (!(options.tolerance >= 0.0) || !std::isfinite(options.tolerance)) {
    throw InvalidArgument("HausdorffCertifier::Certify: tolerance = " +
                          std::to_string(options.tolerance) + ", expected a finite value >= 0 (m)");
  }
  const double cpu_start = internal::ThreadCpuSeconds();
  if (options.decide && !std::isfinite(options.budget)) {
    throw InvalidArgument("HausdorffCertifier::Certify: decide needs a finite budget, got " +
                          std::to_string(options.budget));
  }
  const double tol = options.tolerance > 0.0 ? options.tolerance : 1e-3 * diagonal_;
  const bool closed = winding_.closed();
  HausdorffCertificate out;
  out.input_closed = closed;
  out.piece_bounds.assign(piece_count, 0.0);
  if (f.facets.empty()) {
    out.certified_hausdorff = std::numeric_limits<double>::infinity();
    return out;
  }
  const ConvexSet* pieces = f.pieces;
  const double ptol = f.plane_tolerance;

  // Best f at a boundary point, per piece and overall (0: f ≥ 0, so the sup is ≥ 0).
  std::vector<double> lower(piece_count, 0.0);
  double global_lower = 0.0;
  bool have_witness = false;
  auto offer = [&](std::size_t piece, const Eigen::Vector3d& p, double value) {
    lower[piece] = std::max(lower[piece], value);
    if (value > global_lower || !have_witness) {
      global_lower = std::max(global_lower, value);
      out.lower_bound = global_lower;
      out.witness = p;
      out.witness_piece = piece;
      have_witness = true;
    }
  };
  // The stopping level of a piece (see CertifyOptions::budget).
  auto threshold = [&](std::size_t piece) {
    if (options.decide) {
      return lower[piece] >= options.budget - tol ? std::numeric_limits<double>::infinity()
                                                  : options.budget;
    }
    return std::max(lower[piece] + tol, std::min(global_lower + tol, options.budget));
  };
  // Whether p is in the interior of a piece other than `piece` among the facet's covers
  // (then it is not on ∂A).
  auto interior_elsewhere = [&](const Facets::Facet& facet, const Eigen::Vector3d& p) {
    if (pieces == nullptr) return false;
    for (std::uint32_t k = 0; k < facet.cover_count; ++k) {
      const auto& other = (*pieces)[f.covers[facet.first_cover + k]];
      if (PlaneExcess(other, p) < -ptol) return true;
    }
    return false;
  };
  // Whether all of triangle `s` of `facet` lies off ∂A: in the interior of other pieces,
  // or in closed lower-numbered pieces. One piece holding all three corners decides it.
  // Where S straddles a seam between covers (every corner in some cover, none holding
  // all), the union is tested: S minus the closed cover X is the union of S's clips to
  // the outer sides of X's planes, and each clip must lie in the other covers (two levels
  // of this). Without it, a facet deep inside the union of several pieces of an open input
  // (where f is the distance to the surface, not 0) is subdivided along every seam down to
  // the pieces' overlap width.
  auto limit_of = [&](const Facets::Facet& facet, std::uint32_t j) {
    return j < facet.piece ? ptol : -ptol;
  };
  auto union_covers = [&](auto& self, const Facets::Facet& facet,
                          const std::vector<Eigen::Vector3d>& poly, std::uint32_t skip,
                          int levels) -> bool {
    std::uint32_t best = std::numeric_limits<std::uint32_t>::max();
    std::size_t best_inside = 0;
    for (std::uint32_t k = 0; k < facet.cover_count; ++k) {
      const std::uint32_t j = f.covers[facet.first_cover + k];
      if (j == skip) continue;
      const double limit = limit_of(facet, j);
      std::size_t inside = 0;
      for (const auto& v : poly) inside += PlaneExcess((*pieces)[j], v) <= limit ? 1 : 0;
      if (inside == poly.size()) return true;
      if (inside > best_inside) {
        best_inside = inside;
        best = j;
      }
    }
    if (levels == 0 || best_inside == 0) return false;
    const auto& x = (*pieces)[best];
    const double limit = limit_of(facet, best);
    std::vector<Eigen::Vector3d> clip;
    for (const auto& plane : x.planes) {
      // The part of poly on the outer side of this plane: g(v) = n·v + d − limit ≥ 0.
      clip.clear();
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const Eigen::Vector3d& p = poly[k];
        const Eigen::Vector3d& q = poly[(k + 1) % poly.size()];
        const double gp = plane.head<3>().dot(p) + plane.w() - limit;
        const double gq = plane.head<3>().dot(q) + plane.w() - limit;
        if (gp >= 0.0) clip.push_back(p);
        if ((gp >= 0.0) != (gq >= 0.0)) clip.push_back(p + (gp / (gp - gq)) * (q - p));
      }
      if (clip.empty()) continue;
      if (!self(self, facet, clip, best, levels - 1)) return false;
    }
    return true;
  };
  auto covered = [&](const Facets::Facet& facet, const std::array<Eigen::Vector3d, 3>& s) {
    if (pieces == nullptr) return false;
    std::array<bool, 3> corner_held = {false, false, false};
    for (std::uint32_t k = 0; k < facet.cover_count; ++k) {
      const std::uint32_t j = f.covers[facet.first_cover + k];
      const double limit = limit_of(facet, j);
      const auto& other = (*pieces)[j];
      bool all = true;
      for (int c = 0; c < 3; ++c) {
        const bool in = PlaneExcess(other, s[c]) <= limit;
        corner_held[c] = corner_held[c] || in;
        all = all && in;
      }
      if (all) return true;
    }
    if (!(corner_held[0] && corner_held[1] && corner_held[2])) return false;
    const std::vector<Eigen::Vector3d> poly(s.begin(), s.end());
    return union_covers(union_covers, facet, poly, std::numeric_limits<std::uint32_t>::max(), 2);
  };
  // f at a boundary point, offered as a witness when exactly known.
  auto evaluate_point = [&](const Facets::Facet& facet, std::size_t piece,
                            const Eigen::Vector3d& p) {
    ++out.evaluations;
    const double d = distance_.Distance(p);
    if ((d <= lower[piece] && have_witness) || interior_elsewhere(facet, p)) return;
    if (!closed) {
      offer(piece, p, d);
      return;
    }
    bool exact = false;
    const bool inside = winding_.Inside(p, &exact);
    if (exact) offer(piece, p, inside ? 0.0 : d);
  };

  std::vector<std::vector<Sub>> heaps(piece_count);
  std::vector<double> bound(piece_count, 0.0);  // max upper bound of what was set aside
  // Upper bound of f over triangle s (pushed when above the current threshold, else
  // accounted in `bound`).
  const TriangleMesh& input = distance_.mesh();
  // max over the corners of s of their distance to input triangle t: the distance to one
  // triangle is convex, so it bounds the distance to the surface over all of s.
  auto corner_bound = [&](const std::array<Eigen::Vector3d, 3>& s, std::uint32_t t) {
    const auto& tri = input.triangles[t];
    double worst = 0.0;
    for (const auto& v : s) {
      const Eigen::Vector3d q = ClosestPointOnTriangle(
          v, input.vertices[tri[0]], input.vertices[tri[1]], input.vertices[tri[2]]);
      worst = std::max(worst, (q - v).norm());
    }
    return worst;
  };
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  auto process = [&](std::uint32_t facet_id, const std::array<Eigen::Vector3d, 3>& s,
                     std::uint32_t hint) {
    const Facets::Facet& facet = f.facets[facet_id];
    const std::size_t piece = facet.piece;
    if (covered(facet, s)) return;
    const Eigen::Vector3d c = (s[0] + s[1] + s[2]) / 3.0;
    const double r =
        std::max({(s[0] - c).norm(), (s[1] - c).norm(), (s[2] - c).norm()}) * (1.0 + 1e-12) +
        slack_;
    ++out.evaluations;
    std::uint32_t near = 0;
    const double d = distance_.Distance(c, &near);
    double on_one = corner_bound(s, near);
    if (hint != kNone && hint != near) on_one = std::min(on_one, corner_bound(s, hint));
    double upper = std::min(d + r, on_one) + slack_;
    const bool on_boundary = !interior_elsewhere(facet, c);
    if (!closed) {
      if (on_boundary) offer(piece, c, d);
    } else if (upper > threshold(piece) || (on_boundary && d > lower[piece])) {
      bool exact = false;
      const bool inside = winding_.Inside(c, &exact);
      if (exact && inside) {
        if (d > r + slack_) return;  // the ball of radius d around c holds no surface
        upper = std::min(r, on_one) + slack_;
        if (on_boundary) offer(piece, c, 0.0);
      } else if (exact && on_boundary) {
        offer(piece, c, d);
      }
    }
    if (upper <= threshold(piece) || r <= 4.0 * slack_) {
      bound[piece] = std::max(bound[piece], upper);
      return;
    }
    heaps[piece].push_back({s, upper, facet_id, near});
    std::push_heap(heaps[piece].begin(), heaps[piece].end());
  };

  // Seed the witness with every facet corner, then bound every facet.
  for (std::uint32_t id = 0; id < f.facets.size(); ++id) {
    const auto& facet = f.facets[id];
    for (const auto& p : facet.corners) evaluate_point(facet, facet.piece, p);
  }
  for (std::uint32_t id = 0; id < f.facets.size(); ++id) process(id, f.facets[id].corners, kNone);

  bool capped = false;
  for (std::size_t piece = 0; piece < piece_count; ++piece) {
    auto& heap = heaps[piece];
    while (!heap.empty()) {
      if (heap.front().upper <= threshold(piece) ||
          (options.max_evaluations > 0 && out.evaluations >= options.max_evaluations)) {
        capped = capped || heap.front().upper > threshold(piece);
        bound[piece] = std::max(bound[piece], heap.front().upper);
        break;
      }
      std::pop_heap(heap.begin(), heap.end());
      const Sub sub = heap.back();
      heap.pop_back();
      const auto& [a, b, c] = sub.corners;
      const Eigen::Vector3d ab = 0.5 * (a + b);
      const Eigen::Vector3d bc = 0.5 * (b + c);
      const Eigen::Vector3d ca = 0.5 * (c + a);
      process(sub.facet, {a, ab, ca}, sub.near);
      process(sub.facet, {ab, b, bc}, sub.near);
      process(sub.facet, {ca, bc, c}, sub.near);
      process(sub.facet, {ab, bc, ca}, sub.near);
    }
    heap.clear();
    heap.shrink_to_fit();
    out.piece_bounds[piece] = std::max(bound[piece], std::max(lower[piece], 0.0));
  }
  (void)capped;
  out.certified_hausdorff = 0.0;
  for (double b : out.piece_bounds) out.certified_hausdorff = std::max(out.certified_hausdorff, b);
  if (!have_witness) out.witness = f.facets.front().corners[0];
  out.seconds = internal::ThreadCpuSeconds() - cpu_start;
  return out;
}

}  // namespace kaboum::geometry
