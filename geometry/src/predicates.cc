#include "kaboum/geometry/predicates.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_offset.h"

namespace kaboum::geometry {

BoundedBody MakeBoundedBody(ConvexSet pieces) {
  BoundedBody body;
  for (const ConvexPolytope& p : pieces) {
    if (p.vertices.empty()) throw InvalidArgument("MakeBoundedBody: a convex piece has no vertices");
    body.spheres.push_back(ComputeBoundingSphere(p));
  }
  body.pieces = std::move(pieces);
  return body;
}

BoundedScene::BoundedScene(std::vector<Body> bodies) : bodies_(std::move(bodies)) {
  std::vector<Aabb> boxes;
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const Body& body = bodies_[b];
    for (std::size_t k = 0; k < body.body.pieces.size(); ++k) {
      const BoundingSphere& sphere = body.body.spheres[k];
      pieces_.push_back({MakeShape(body.body.pieces[k], body.X_WO), static_cast<int>(b),
                         body.X_WO * sphere.center, sphere.radius});
      Aabb box;
      for (const Eigen::Vector3d& v : body.body.pieces[k].vertices) {
        const Eigen::Vector3d w = body.X_WO * v;
        box.Extend({w, w});
      }
      boxes.push_back(box);
    }
  }
  tree_ = AabbTree(boxes);
}

bool BoundedScene::Collides(const ConvexShape& shape, const Aabb& box, double margin,
                            int* hit_body) const {
  GjkOptions options;
  options.margin = margin;
  return tree_.Query(box, margin, [&](int i) {
    if (!GjkCollide(shape, pieces_[i].shape, options).collide) return false;
    if (hit_body) *hit_body = pieces_[i].body;
    return true;
  });
}

bool BoundedScene::MayCollide(const Eigen::Vector3d& center, double radius, double margin) const {
  const Aabb box{center.array() - radius, center.array() + radius};
  return tree_.Query(box, margin, [&](int i) {
    const double r = radius + pieces_[i].radius + margin;
    return (pieces_[i].center - center).squaredNorm() <= r * r;
  });
}

bool BoundedScene::Collides(const ConvexShape& shape, const Eigen::Vector3d& center, double radius,
                            double margin, int* hit_body) const {
  GjkOptions options;
  options.margin = margin;
  const Aabb box{center.array() - radius, center.array() + radius};
  return tree_.Query(box, margin, [&](int i) {
    const Piece& piece = pieces_[i];
    const double r = radius + piece.radius + margin;
    if ((piece.center - center).squaredNorm() > r * r) return false;
    if (!GjkCollide(shape, piece.shape, options).collide) return false;
    if (hit_body) *hit_body = piece.body;
    return true;
  });
}

BoundedRobot::BoundedRobot(const RobotModel& model) : model_(&model) {
  for (const Link& link : model.links()) {
    links_.push_back(MakeBoundedBody(link.convex));
    ConvexPolytope all;
    for (const ConvexPolytope& p : link.convex) all.vertices.insert(all.vertices.end(), p.vertices.begin(), p.vertices.end());
    link_spheres_.push_back(ComputeBoundingSphere(all));
  }
}

std::size_t BoundedRobot::num_pieces() const {
  std::size_t n = 0;
  for (const BoundedBody& b : links_) n += b.pieces.size();
  return n;
}

namespace {

bool SpheresApart(const BoundingSphere& a, const Pose& X_WA, const BoundingSphere& b,
                  const Pose& X_WB, double margin) {
  const double r = a.radius + b.radius + margin;
  return (X_WA * a.center - X_WB * b.center).squaredNorm() > r * r;
}

// Pieces of a placed body vs the scene.
bool BodyVsScene(const BoundedBody& body, const Pose& X_WB, const BoundedScene& scene,
                 double margin) {
  for (std::size_t k = 0; k < body.pieces.size(); ++k) {
    const ConvexShape shape = MakeShape(body.pieces[k], X_WB);
    if (scene.Collides(shape, X_WB * body.spheres[k].center, body.spheres[k].radius, margin)) return true;
  }
  return false;
}

}  // namespace

bool BodiesCollide(const BoundedBody& a, const Pose& X_WA, const BoundedBody& b,
                   const Pose& X_WB, const PredicateOptions& options) {
  GjkOptions gjk;
  gjk.margin = options.margin;
  for (std::size_t i = 0; i < a.pieces.size(); ++i) {
    for (std::size_t j = 0; j < b.pieces.size(); ++j) {
      if (SpheresApart(a.spheres[i], X_WA, b.spheres[j], X_WB, options.margin)) continue;
      if (GjkCollide(MakeShape(a.pieces[i], X_WA), MakeShape(b.pieces[j], X_WB), gjk).collide)
        return true;
    }
  }
  return false;
}

DistanceBounds BodiesDistance(const BoundedBody& a, const Pose& X_WA, const BoundedBody& b,
                              const Pose& X_WB) {
  DistanceBounds d{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (const ConvexPolytope& pa : a.pieces) {
    for (const ConvexPolytope& pb : b.pieces) {
      const GjkResult r = GjkDistance(MakeShape(pa, X_WA), MakeShape(pb, X_WB));
      d.lower = std::min(d.lower, r.distance_lower);
      d.upper = std::min(d.upper, r.distance_upper);
    }
  }
  return d;
}

bool RobotCollides(const BoundedRobot& robot, const std::vector<Pose>& X_WL,
                   const BoundedScene& scene, const PredicateOptions& options,
                   const std::vector<HeldObject>& held) {
  const std::size_t n = robot.model().num_links();
  if (X_WL.size() != n)
    throw InvalidArgument("RobotCollides: " + std::to_string(X_WL.size()) + " link poses, expected " +
                          std::to_string(n));
  for (std::size_t l = 0; l < n; ++l) {
    const BoundedBody& body = robot.link_body(static_cast<int>(l));
    if (body.pieces.empty()) continue;
    // One query for the whole link first: most links are far from every scene piece.
    if (body.pieces.size() > 1) {
      const BoundingSphere& s = robot.link_sphere(static_cast<int>(l));
      if (!scene.MayCollide(X_WL[l] * s.center, s.radius, options.margin)) continue;
    }
    if (BodyVsScene(body, X_WL[l], scene, options.margin)) return true;
  }
  for (const HeldObject& h : held) {
    if (BodyVsScene(*h.body, X_WL.at(h.link) * h.X_LO, scene, options.margin)) return true;
  }
  return false;
}

bool RobotSelfCollides(const BoundedRobot& robot, const std::vector<Pose>& X_WL,
                       const PredicateOptions& options, const std::vector<HeldObject>& held) {
  const RobotModel& model = robot.model();
  for (const auto& [a, b] : model.self_check_pairs()) {
    if (BodiesCollide(robot.link_body(a), X_WL[a], robot.link_body(b), X_WL[b], options)) return true;
  }
  const auto& allowed = model.allowed_self_pairs();
  for (const HeldObject& h : held) {
    for (int l = 0; l < static_cast<int>(model.num_links()); ++l) {
      if (l == h.link || robot.link_body(l).pieces.empty()) continue;
      if (std::binary_search(allowed.begin(), allowed.end(), std::pair<int, int>(std::min(l, h.link), std::max(l, h.link)))) continue;
      if (BodiesCollide(*h.body, X_WL[h.link] * h.X_LO, robot.link_body(l), X_WL[l], options)) return true;
    }
  }
  return false;
}

bool BodyInside(const BoundedBody& inner, const Pose& X_WI, const ConvexSet& outer,
                const Pose& X_WO, double depth) {
  const Pose X_OI = X_WO.inverse() * X_WI;
  for (const ConvexPolytope& piece : inner.pieces) {
    bool contained = false;
    for (const ConvexPolytope& container : outer) {
      if (container.planes.empty()) continue;
      bool all = true;
      for (const Eigen::Vector3d& v : piece.vertices) {
        const Eigen::Vector3d p = X_OI * v;
        for (const Eigen::Vector4d& plane : container.planes) {
          if (plane.head<3>().dot(p) + plane.w() > -depth) {
            all = false;
            break;
          }
        }
        if (!all) break;
      }
      if (all) {
        contained = true;
        break;
      }
    }
    if (!contained) return false;
  }
  return true;
}

InclusionContainer MakeInclusionContainer(const ConvexSet& pieces, double epsilon) {
  if (!(epsilon >= 0) || !std::isfinite(epsilon))
    throw InvalidArgument("MakeInclusionContainer: epsilon is " + std::to_string(epsilon) +
                          ", expected a finite value >= 0 (m)");
  InclusionContainer container;
  container.epsilon = epsilon;
  for (const ConvexPolytope& piece : pieces) {
    ConvexPolytope trimmed = TrimConvex(piece, epsilon);
    if (!trimmed.vertices.empty() && !trimmed.planes.empty()) container.trimmed.push_back(std::move(trimmed));
  }
  return container;
}

bool BodyInside(const BoundedBody& inner, const Pose& X_WI, const InclusionContainer& outer,
                const Pose& X_WO) {
  return BodyInside(inner, X_WI, outer.trimmed, X_WO, 0.0);
}

}  // namespace kaboum::geometry
