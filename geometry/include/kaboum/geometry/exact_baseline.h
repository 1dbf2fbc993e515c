#pragma once
/// @file
/// The exact baseline: collision and distance on the original triangle meshes with FCL
/// (OBBRSS bounding-volume hierarchies). It is the oracle of the bounded-predicate tests
/// and the "conventional" column of the benchmarks. FCL stays a private dependency: the
/// BVH lives behind ExactMesh.
///
/// Mesh–mesh queries see surfaces only: a mesh entirely inside another (no crossing
/// triangles) is reported as separated, at the distance between the surfaces. Callers
/// that care (the tests do) check containment separately.

#include <memory>
#include <type_traits>
#include <vector>

#include "kaboum/geometry/broad_phase.h"
#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"
#include "kaboum/geometry/pose.h"
#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// An immutable FCL BVH (OBBRSS) over one triangle mesh. Thread safe to query.
class ExactMesh {
 public:
  /// Builds the hierarchy. O(n log n). Precondition: at least one triangle (throws
  /// kaboum::InvalidArgument otherwise).
  explicit ExactMesh(const TriangleMesh& mesh);
  ~ExactMesh();
  ExactMesh(ExactMesh&&) noexcept;
  ExactMesh& operator=(ExactMesh&&) noexcept;

  /// A ball holding every vertex, in the mesh's frame: centred on the bounding box, its
  /// radius padded (relative and absolute 1e-12) so that rounding never excludes a vertex.
  const Eigen::Vector3d& ball_centre() const { return ball_centre_; }
  double ball_radius() const { return ball_radius_; }

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
  Eigen::Vector3d ball_centre_ = Eigen::Vector3d::Zero();
  double ball_radius_ = 0.0;
};

/// Whether the two meshes' bounding balls (ball_centre, ball_radius) overlap at these
/// poses. false proves ExactCollide false: a cheap cull for dense checks. The exact
/// baseline's own figures (benchmarks, the paper's conventional column) call ExactCollide
/// on every pair without it.
bool ExactBallsOverlap(const ExactMesh& a, const Pose& X_WA, const ExactMesh& b, const Pose& X_WB);

/// Whether the two meshes' triangles intersect (FCL collide).
bool ExactCollide(const ExactMesh& a, const Pose& X_WA, const ExactMesh& b, const Pose& X_WB);

/// Distance (m) between the two meshes' surfaces, 0 if they intersect (FCL distance).
double ExactDistance(const ExactMesh& a, const Pose& X_WA, const ExactMesh& b, const Pose& X_WB);

/// Exact meshes of every link of a robot (empty entries for links without geometry).
class ExactRobot {
 public:
  explicit ExactRobot(const RobotModel& model);
  const RobotModel& model() const { return *model_; }
  /// nullptr for a link without triangles.
  const ExactMesh* link_mesh(int link) const { return meshes_[link].get(); }

 private:
  const RobotModel* model_;
  std::vector<std::unique_ptr<ExactMesh>> meshes_;
};

/// An object of an exact scene: a mesh at a world pose.
struct ExactObject {
  const ExactMesh* mesh = nullptr;  ///< not owned
  Pose X_WO = Pose::Identity();
};

/// Whether any robot link (at world poses X_WL, from ComputeLinkPoses) intersects any object.
bool ExactRobotCollides(const ExactRobot& robot, const std::vector<Pose>& X_WL,
                        const std::vector<ExactObject>& objects);

/// Smallest distance between any robot link and any object (0 on intersection).
double ExactRobotDistance(const ExactRobot& robot, const std::vector<Pose>& X_WL,
                          const std::vector<ExactObject>& objects);

/// Baseline for benchmarks: one convex polytope as an fcl::Convex (FCL's own GJK path).
/// Precondition: `polytope.faces` is filled (as ComputeConvexHull does).
class FclConvex {
 public:
  explicit FclConvex(const ConvexPolytope& polytope);
  ~FclConvex();
  FclConvex(FclConvex&&) noexcept;
  FclConvex& operator=(FclConvex&&) noexcept;
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// fcl::collide on two FclConvex with the libccd GJK solver (FCL's default for convex).
bool FclConvexCollide(const FclConvex& a, const Pose& X_WA, const FclConvex& b, const Pose& X_WB);

/// Baseline for the broad phase: FCL's DynamicAABBTreeCollisionManager over fixed boxes,
/// with the query interface of AabbTree (broad_phase.h), so the same narrow phase can run
/// behind either tree. Not thread safe (the query object is reused).
class FclAabbTree {
 public:
  /// Registers one FCL object per box (its AABB equals the box) and builds the tree.
  explicit FclAabbTree(const std::vector<Aabb>& boxes);
  ~FclAabbTree();
  FclAabbTree(FclAabbTree&&) noexcept;
  FclAabbTree& operator=(FclAabbTree&&) noexcept;

  /// Calls `visit(index)` for every box overlapping `query` grown by `margin`; stops early
  /// and returns true as soon as `visit` returns true (AabbTree::Query's contract).
  template <typename Visit>
  bool Query(const Aabb& query, double margin, Visit&& visit) {
    auto thunk = [](void* context, int index) { return (*static_cast<std::remove_reference_t<Visit>*>(context))(index); };
    return QueryImpl(query, margin, thunk, &visit);
  }

  struct Impl;

 private:
  bool QueryImpl(const Aabb& query, double margin, bool (*visit)(void*, int), void* context);
  std::unique_ptr<Impl> impl_;
};

}  // namespace kaboum::geometry
