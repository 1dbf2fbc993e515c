#include "kaboum/geometry/swept_volume.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <string>

#include "kaboum/common/error.h"
#include "kaboum/geometry/kinematics.h"

namespace kaboum::geometry {
namespace {

Aabb PieceBox(const BoundingSphere& s, const Pose& X0, const Pose& X1, double margin) {
  Aabb box = SphereAabb(s, X0, margin);
  box.Extend(SphereAabb(s, X1, margin));
  return box;
}

// Baginski's bound (Eq. 2) plus the prismatic coupling term, for one sub-segment.
double Deviation(double reach, double revolute, double prismatic) {
  const double half = std::min(revolute / 2, std::acos(-1.0) / 2);
  return reach * (1 - std::cos(half)) + prismatic * revolute / 4;
}

}  // namespace

SweptVolume ComputeSweptVolume(const BoundedRobot& robot, const Pose& X_WB,
                               const std::vector<Eigen::VectorXd>& path,
                               const SweptVolumeOptions& options,
                               const std::vector<HeldObject>& held) {
  const RobotModel& model = robot.model();
  if (!(options.epsilon > 0) || !std::isfinite(options.epsilon))
    throw InvalidArgument("SweptVolumeOptions::epsilon is " + std::to_string(options.epsilon) +
                          ", expected a finite value > 0 (metres)");
  if (path.empty())
    throw InvalidArgument("ComputeSweptVolume: empty path (expected >= 1 configuration)");
  for (std::size_t k = 0; k < path.size(); ++k) {
    if (path[k].size() != model.num_dofs())
      throw InvalidArgument("ComputeSweptVolume: path[" + std::to_string(k) + "] has " +
                            std::to_string(path[k].size()) + " entries, expected " +
                            std::to_string(model.num_dofs()));
  }
  const double budget = options.epsilon / 2;
  SweptVolume sv;
  sv.epsilon = options.epsilon;

  // Bodies that sweep: each link with pieces, and each held object (on its holder's dofs).
  struct Sweeper {
    const BoundedBody* body;
    int link;
    Pose X_LO;
    bool is_held;
  };
  std::vector<Sweeper> sweepers;
  for (int l = 0; l < static_cast<int>(model.num_links()); ++l)
    if (!robot.link_body(l).pieces.empty())
      sweepers.push_back({&robot.link_body(l), l, Pose::Identity(), false});
  for (const HeldObject& h : held) sweepers.push_back({h.body, h.link, h.X_LO, true});

  const std::size_t segments = path.size() == 1 ? 1 : path.size() - 1;
  // The sub-segments of each (segment, sweeper) first, so the pieces are allocated once.
  struct Cut {
    int n = 1;
    double margin = 0.0;
  };
  std::vector<Cut> cuts(segments * sweepers.size());
  std::size_t total = 0;
  for (std::size_t k = 0; k < segments; ++k) {
    const Eigen::VectorXd& qa = path[k];
    const Eigen::VectorXd& qb = path.size() == 1 ? path[k] : path[k + 1];
    for (std::size_t w = 0; w < sweepers.size(); ++w) {
      const Sweeper& s = sweepers[w];
      // Held objects extend the holder's reach by their own extent.
      double reach = model.link_reach(s.link);
      if (s.is_held) {
        double extra = 0;
        for (const ConvexPolytope& p : s.body->pieces)
          for (const Eigen::Vector3d& v : p.vertices) extra = std::max(extra, (s.X_LO * v).norm());
        reach += extra;
      }
      double revolute = 0, prismatic = 0;
      for (int d : model.dofs_moving(s.link)) {
        const Joint& j = model.joints()[model.joint_of_dof(d)];
        double scale = 1.0;
        // Mimic joints driven by d scale its motion; take the largest multiplier.
        for (const Joint& other : model.joints())
          if (other.mimic && other.mimic->joint == model.joint_of_dof(d))
            scale = std::max(scale, std::abs(other.mimic->multiplier));
        const double step = scale * std::abs(qb[d] - qa[d]);
        (j.type == JointType::kPrismatic ? prismatic : revolute) += step;
      }
      int n = 1;
      if (revolute > 0 && reach > 0)
        n = std::max(1, static_cast<int>(std::ceil(revolute / std::sqrt(8 * budget / reach))));
      while (Deviation(reach, revolute / n, prismatic / n) > budget) {
        n = n < 1024 ? n * 2 : n + n / 2;
        if (n > options.max_subsegments) break;
      }
      if (n > options.max_subsegments)
        throw LimitExceeded("ComputeSweptVolume: link '" + model.links()[s.link].name + "' needs " +
                            std::to_string(n) + " sub-segments on segment " + std::to_string(k) +
                            " (limit " + std::to_string(options.max_subsegments) + ")");
      Cut& cut = cuts[k * sweepers.size() + w];
      cut.n = n;
      cut.margin = (path.size() == 1) ? 0.0 : Deviation(reach, revolute / n, prismatic / n);
      total += static_cast<std::size_t>(n) * s.body->pieces.size();
    }
  }
  sv.pieces.reserve(total);

  for (std::size_t k = 0; k < segments; ++k) {
    const Eigen::VectorXd& qa = path[k];
    const Eigen::VectorXd& qb = path.size() == 1 ? path[k] : path[k + 1];
    std::map<std::pair<int, int>, std::vector<Pose>> fk_cache;  // (i, n) -> link poses
    auto poses_at = [&](int i, int n) -> const std::vector<Pose>& {
      const int g = std::gcd(i, n);
      auto key = std::make_pair(i / g, n / g);
      auto it = fk_cache.find(key);
      if (it != fk_cache.end()) return it->second;
      std::vector<Pose> X;
      const double t = static_cast<double>(key.first) / key.second;
      ComputeLinkPoses(model, X_WB, qa + t * (qb - qa), &X);
      return fk_cache.emplace(key, std::move(X)).first->second;
    };
    for (std::size_t w = 0; w < sweepers.size(); ++w) {
      const Sweeper& s = sweepers[w];
      const int n = cuts[k * sweepers.size() + w].n;
      const double margin = cuts[k * sweepers.size() + w].margin;
      for (int i = 0; i < n; ++i) {
        const Pose X0 = poses_at(i, n)[s.link] * s.X_LO;
        const Pose X1 = poses_at(i + 1, n)[s.link] * s.X_LO;
        for (std::size_t p = 0; p < s.body->pieces.size(); ++p) {
          SweptPiece piece;
          piece.polytope = &s.body->pieces[p];
          piece.sphere = s.body->spheres[p];
          piece.X_W0 = X0;
          piece.X_W1 = X1;
          piece.margin = margin;
          piece.link = s.is_held ? -1 : s.link;
          piece.s0 = static_cast<double>(k) + static_cast<double>(i) / n;
          piece.s1 = static_cast<double>(k) + static_cast<double>(i + 1) / n;
          piece.box = PieceBox(piece.sphere, X0, X1, margin);
          sv.bounds.Extend(piece.box);
          sv.pieces.push_back(piece);
        }
      }
    }
  }
  return sv;
}

namespace {

// The predicates over `count` pieces, the i-th at(i) (a whole volume's, or a subset's).
template <class At>
bool PiecesCollide(std::size_t count, const At& at, const BoundedScene& scene,
                   const PredicateOptions& options) {
  for (std::size_t i = 0; i < count; ++i) {
    const SweptPiece& piece = at(i);
    // A sphere around both poses' spheres (plus the piece margin) for the broad phase.
    const Eigen::Vector3d c0 = piece.X_W0 * piece.sphere.center,
                          c1 = piece.X_W1 * piece.sphere.center;
    const double radius = 0.5 * (c1 - c0).norm() + piece.sphere.radius + piece.margin;
    if (scene.Collides(piece.shape(), 0.5 * (c0 + c1), radius, options.margin)) return true;
  }
  return false;
}

template <class At>
bool PiecesCollide(std::size_t count, const At& at, const Aabb& bounds, const BoundedBody& body,
                   const Pose& X_WO, const PredicateOptions& options) {
  GjkOptions gjk;
  gjk.margin = options.margin;
  for (std::size_t k = 0; k < body.pieces.size(); ++k) {
    const Aabb box = SphereAabb(body.spheres[k], X_WO);
    if (!box.Overlaps(bounds, options.margin)) continue;
    const ConvexShape shape = MakeShape(body.pieces[k], X_WO);
    for (std::size_t i = 0; i < count; ++i) {
      const SweptPiece& piece = at(i);
      if (!piece.box.Overlaps(box, options.margin)) continue;
      if (GjkCollide(piece.shape(), shape, gjk).collide) return true;
    }
  }
  return false;
}

}  // namespace

bool SweptCollides(const SweptVolume& swept, const BoundedScene& scene,
                   const PredicateOptions& options) {
  const auto at = [&swept](std::size_t i) -> const SweptPiece& { return swept.pieces[i]; };
  return PiecesCollide(swept.pieces.size(), at, scene, options);
}

bool SweptCollides(const SweptVolume& swept, const BoundedBody& body, const Pose& X_WO,
                   const PredicateOptions& options) {
  const auto at = [&swept](std::size_t i) -> const SweptPiece& { return swept.pieces[i]; };
  return PiecesCollide(swept.pieces.size(), at, swept.bounds, body, X_WO, options);
}

bool SweptCollides(const SweptVolume& swept, const SweptSubset& subset, const BoundedScene& scene,
                   const PredicateOptions& options) {
  const auto at = [&](std::size_t i) -> const SweptPiece& {
    return swept.pieces[subset.indices[i]];
  };
  return PiecesCollide(subset.indices.size(), at, scene, options);
}

bool SweptCollides(const SweptVolume& swept, const SweptSubset& subset, const BoundedBody& body,
                   const Pose& X_WO, const PredicateOptions& options) {
  const auto at = [&](std::size_t i) -> const SweptPiece& {
    return swept.pieces[subset.indices[i]];
  };
  return PiecesCollide(subset.indices.size(), at, subset.bounds, body, X_WO, options);
}

bool SweptCollides(const SweptVolume& a, const SweptVolume& b, const PredicateOptions& options) {
  if (!a.bounds.Overlaps(b.bounds, options.margin)) return false;
  std::vector<Aabb> boxes;
  boxes.reserve(b.pieces.size());
  for (const SweptPiece& p : b.pieces) boxes.push_back(p.box);
  const AabbTree tree(boxes);
  GjkOptions gjk;
  gjk.margin = options.margin;
  for (const SweptPiece& pa : a.pieces) {
    const ConvexShape sa = pa.shape();
    if (tree.Query(pa.box, options.margin,
                   [&](int j) { return GjkCollide(sa, b.pieces[j].shape(), gjk).collide; }))
      return true;
  }
  return false;
}

}  // namespace kaboum::geometry
