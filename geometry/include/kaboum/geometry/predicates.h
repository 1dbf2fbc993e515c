#pragma once
/// @file
/// Bounded geometric predicates (paper Definition 1) on enclosing convex models: (1)
/// model–model collision and robot configuration vs scene, robot self-collision with the
/// model's adjacency-aware allowed pairs, and (4) inclusion m0 ⊂ m1. The swept-volume
/// predicates (2) and (3) are in swept_volume.h.
///
/// One-sidedness: bodies are unions of convex pieces that *enclose* the real geometry, so
/// "collision free" is only reported when every piece pair is certified apart by GJK
/// (gjk.h); "inside" only when every inner piece lies in one outer piece (whose planes
/// should be the ε-trimmed, i.e. enclosed, model of the container). The optional margin
/// is the ε-enlargement, applied as a GJK margin.

#include <string>
#include <vector>

#include "kaboum/geometry/broad_phase.h"
#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/gjk.h"
#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// A rigid body ready for the predicates: convex pieces in the body frame and one bounding
/// sphere per piece.
struct BoundedBody {
  ConvexSet pieces;
  std::vector<BoundingSphere> spheres;
};

/// Computes the spheres. Throws kaboum::InvalidArgument if a piece has no vertex.
BoundedBody MakeBoundedBody(ConvexSet pieces);

/// Options of the bounded predicates.
struct PredicateOptions {
  /// Separation (m, ≥ 0) still counted as collision: the ε-enlargement. Default 0, since
  /// enclosing pieces already give one-sided answers for static queries.
  double margin = 0.0;
};

/// An object held by a robot: it moves rigidly with `link`.
struct HeldObject {
  int link = -1;
  const BoundedBody* body = nullptr;  ///< not owned
  Pose X_LO = Pose::Identity();       ///< object pose in the link frame
};

/// A static world of bodies at fixed poses, with an AABB tree over all their pieces.
/// Immutable after construction; queries are thread safe.
class BoundedScene {
 public:
  struct Body {
    std::string name;
    BoundedBody body;
    Pose X_WO = Pose::Identity();
  };
  explicit BoundedScene(std::vector<Body> bodies);

  const std::vector<Body>& bodies() const { return bodies_; }
  std::size_t num_pieces() const { return pieces_.size(); }

  /// Whether `shape` (whose world box is `box`, already grown by the shape's own margin)
  /// comes within `margin` of any scene piece. Sets *hit_body to the body hit, if given.
  bool Collides(const ConvexShape& shape, const Aabb& box, double margin,
                int* hit_body = nullptr) const;
  /// Whether any scene piece's bounding sphere comes within `margin` of the world sphere
  /// (center, radius): false means nothing inside that sphere can collide. Broad phase only.
  bool MayCollide(const Eigen::Vector3d& center, double radius, double margin) const;
  /// Same, with a world bounding sphere of the shape (margin included) for a cheaper
  /// rejection of candidates whose boxes overlap.
  bool Collides(const ConvexShape& shape, const Eigen::Vector3d& center, double radius,
                double margin, int* hit_body = nullptr) const;

 private:
  struct Piece {
    ConvexShape shape;
    int body;
    Eigen::Vector3d center;  ///< world bounding sphere
    double radius;
  };
  std::vector<Body> bodies_;
  std::vector<Piece> pieces_;
  AabbTree tree_;
};

/// The links of one robot as bounded bodies. Borrows `model` (must outlive this).
class BoundedRobot {
 public:
  explicit BoundedRobot(const RobotModel& model);
  const RobotModel& model() const { return *model_; }
  const BoundedBody& link_body(int link) const { return links_[link]; }
  /// A sphere (link frame) around all of the link's pieces; radius 0 without pieces.
  const BoundingSphere& link_sphere(int link) const { return link_spheres_[link]; }
  /// Total convex pieces over all links.
  std::size_t num_pieces() const;

 private:
  const RobotModel* model_;
  std::vector<BoundedBody> links_;
  std::vector<BoundingSphere> link_spheres_;
};

/// (1) Whether two placed bodies collide (within the margin).
bool BodiesCollide(const BoundedBody& a, const Pose& X_WA, const BoundedBody& b,
                   const Pose& X_WB, const PredicateOptions& options = {});

/// Bounds on the distance between two placed bodies (min over piece pairs); lower is a
/// certified lower bound of the distance between the bodies' convex models.
struct DistanceBounds {
  double lower = 0.0;
  double upper = 0.0;
};
DistanceBounds BodiesDistance(const BoundedBody& a, const Pose& X_WA, const BoundedBody& b,
                              const Pose& X_WB);

/// (1) Whether the robot with link poses X_WL (from ComputeLinkPoses) and its held objects
/// collides with the scene. Broad phase: piece bounding spheres vs the scene's AABB tree.
bool RobotCollides(const BoundedRobot& robot, const std::vector<Pose>& X_WL,
                   const BoundedScene& scene, const PredicateOptions& options = {},
                   const std::vector<HeldObject>& held = {});

/// Whether two links not in the model's allowed pairs collide (and held objects with links
/// other than their holder and its allowed partners).
bool RobotSelfCollides(const BoundedRobot& robot, const std::vector<Pose>& X_WL,
                       const PredicateOptions& options = {},
                       const std::vector<HeldObject>& held = {});

/// (4) Whether `inner` (placed at X_WI) is certainly inside `outer` (at X_WO): every inner
/// piece's vertices lie at least `depth` (m) inside one single outer piece's planes. Outer
/// pieces need planes (pieces without planes never contain anything). Pass the container's
/// ε-trimmed pieces (see InclusionContainer) so "inside" is never reported when the real
/// body is not inside.
bool BodyInside(const BoundedBody& inner, const Pose& X_WI, const ConvexSet& outer,
                const Pose& X_WO, double depth = 0.0);

/// The container side of inclusion (paper §4.3): the ε-trimmed pieces of the container's
/// convex model (TrimConvex, convex_offset.h): every point lies at least ε inside its
/// piece. One-sidedness needs the trimmed pieces inside the real container: true for any
/// ε ≥ 0 when the pieces are exact (the hull of a convex container, Link::convex_error 0).
/// A decomposition sticks out by up to ε_d and may round off concave edges and corners, so
/// trim by ε ≥ ε_d / sin(α/2), α the narrowest opening angle of a concave edge or gap of the
/// container: ε ≥ √2·ε_d for right-angle concave edges, √3·ε_d for right-angle concave
/// corners (the budget ε_d = ε/2 of urdf_loader.h gives 2·ε_d). Precision: a body at least
/// ε inside one single convex piece is reported inside.
struct InclusionContainer {
  ConvexSet trimmed;     ///< non-empty trimmed pieces, container frame
  double epsilon = 0.0;  ///< the trim depth (m)
};

/// Trims every piece by `epsilon` (m); pieces thinner than 2ε vanish. Throws
/// kaboum::InvalidArgument for a negative or non-finite ε. Cost: one dual hull per piece.
InclusionContainer MakeInclusionContainer(const ConvexSet& pieces, double epsilon);

/// (4) Whether `inner` (at X_WI) is certainly inside the container (at X_WO): every inner
/// piece lies inside one single trimmed piece.
bool BodyInside(const BoundedBody& inner, const Pose& X_WI, const InclusionContainer& outer,
                const Pose& X_WO);

}  // namespace kaboum::geometry
