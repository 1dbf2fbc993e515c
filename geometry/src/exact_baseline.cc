#include "kaboum/geometry/exact_baseline.h"

#include <algorithm>
#include <cstdint>
#include <limits>

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/convex.h>

#include "kaboum/common/error.h"

namespace kaboum::geometry {

struct ExactMesh::Impl {
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> bvh;
};

namespace {

fcl::Transform3d ToFcl(const Pose& X) {
  fcl::Transform3d T = fcl::Transform3d::Identity();
  T.linear() = X.linear();
  T.translation() = X.translation();
  return T;
}

}  // namespace

ExactMesh::ExactMesh(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw InvalidArgument("ExactMesh: mesh has no triangles (expected >= 1)");
  std::vector<fcl::Vector3d> vertices(mesh.vertices.begin(), mesh.vertices.end());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
  impl_->bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  impl_->bvh->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size()));
  impl_->bvh->addSubModel(vertices, triangles);
  impl_->bvh->endModel();
  impl_->bvh->computeLocalAABB();
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  ball_centre_ = 0.5 * (lo + hi);
  double r = 0;
  for (const auto& v : mesh.vertices) r = std::max(r, (v - ball_centre_).norm());
  ball_radius_ = r * (1 + 1e-12) + 1e-12;
}

ExactMesh::~ExactMesh() = default;
ExactMesh::ExactMesh(ExactMesh&&) noexcept = default;
ExactMesh& ExactMesh::operator=(ExactMesh&&) noexcept = default;

bool ExactBallsOverlap(const ExactMesh& a, const Pose& X_WA, const ExactMesh& b, const Pose& X_WB) {
  const double r = a.ball_radius() + b.ball_radius();
  return (X_WA * a.ball_centre() - X_WB * b.ball_centre()).squaredNorm() <= r * r;
}

bool ExactCollide(const ExactMesh& a, const Pose& X_WA, const ExactMesh& b, const Pose& X_WB) {
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(a.impl().bvh.get(), ToFcl(X_WA), b.impl().bvh.get(), ToFcl(X_WB), request, result);
  return result.isCollision();
}

double ExactDistance(const ExactMesh& a, const Pose& X_WA, const ExactMesh& b, const Pose& X_WB) {
  if (ExactCollide(a, X_WA, b, X_WB)) return 0.0;
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  fcl::distance(a.impl().bvh.get(), ToFcl(X_WA), b.impl().bvh.get(), ToFcl(X_WB), request, result);
  return std::max(0.0, result.min_distance);
}

ExactRobot::ExactRobot(const RobotModel& model) : model_(&model) {
  for (const Link& link : model.links()) {
    meshes_.push_back(link.mesh.triangles.empty() ? nullptr : std::make_unique<ExactMesh>(link.mesh));
  }
}

bool ExactRobotCollides(const ExactRobot& robot, const std::vector<Pose>& X_WL,
                        const std::vector<ExactObject>& objects) {
  for (std::size_t l = 0; l < X_WL.size(); ++l) {
    const ExactMesh* mesh = robot.link_mesh(static_cast<int>(l));
    if (!mesh) continue;
    for (const ExactObject& o : objects)
      if (ExactCollide(*mesh, X_WL[l], *o.mesh, o.X_WO)) return true;
  }
  return false;
}

double ExactRobotDistance(const ExactRobot& robot, const std::vector<Pose>& X_WL,
                          const std::vector<ExactObject>& objects) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t l = 0; l < X_WL.size(); ++l) {
    const ExactMesh* mesh = robot.link_mesh(static_cast<int>(l));
    if (!mesh) continue;
    for (const ExactObject& o : objects) best = std::min(best, ExactDistance(*mesh, X_WL[l], *o.mesh, o.X_WO));
  }
  return best;
}

struct FclConvex::Impl {
  std::shared_ptr<fcl::Convexd> convex;
};

FclConvex::FclConvex(const ConvexPolytope& polytope) : impl_(std::make_unique<Impl>()) {
  if (polytope.faces.empty()) throw InvalidArgument("FclConvex: polytope has no faces (expected a hull with faces)");
  auto vertices = std::make_shared<std::vector<fcl::Vector3d>>(polytope.vertices.begin(), polytope.vertices.end());
  auto faces = std::make_shared<std::vector<int>>();
  for (const auto& f : polytope.faces) {
    faces->push_back(static_cast<int>(f.size()));
    faces->insert(faces->end(), f.begin(), f.end());
  }
  impl_->convex = std::make_shared<fcl::Convexd>(vertices, static_cast<int>(polytope.faces.size()), faces);
}
FclConvex::~FclConvex() = default;
FclConvex::FclConvex(FclConvex&&) noexcept = default;
FclConvex& FclConvex::operator=(FclConvex&&) noexcept = default;

bool FclConvexCollide(const FclConvex& a, const Pose& X_WA, const FclConvex& b, const Pose& X_WB) {
  fcl::CollisionRequestd request;
  request.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::CollisionResultd result;
  fcl::collide(a.impl().convex.get(), ToFcl(X_WA), b.impl().convex.get(), ToFcl(X_WB), request, result);
  return result.isCollision();
}

namespace {

// A collision object whose world AABB is set directly (FCL's tree reads only the AABB of
// the query object; no geometry is ever tested).
class QueryObject : public fcl::CollisionObjectd {
 public:
  QueryObject() : fcl::CollisionObjectd(std::make_shared<fcl::Boxd>(1, 1, 1)) {}
  void SetBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) { aabb = fcl::AABBd(lo, hi); }
};

struct QueryContext {
  bool (*visit)(void*, int);
  void* context;
  bool stopped = false;
};

bool Callback(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* data) {
  auto* q = static_cast<QueryContext*>(data);
  // The tree calls back with (tree object, query) or (query, tree object).
  const fcl::CollisionObjectd* hit = a->getUserData() ? a : b;
  const int index = static_cast<int>(reinterpret_cast<std::intptr_t>(hit->getUserData())) - 1;
  q->stopped = q->visit(q->context, index);
  return q->stopped;
}

}  // namespace

struct FclAabbTree::Impl {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> objects;
  fcl::DynamicAABBTreeCollisionManagerd manager;
  QueryObject query;
};

FclAabbTree::FclAabbTree(const std::vector<Aabb>& boxes) : impl_(std::make_unique<Impl>()) {
  std::vector<fcl::CollisionObjectd*> registered;
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const Eigen::Vector3d size = (boxes[i].hi - boxes[i].lo).cwiseMax(0.0);
    auto object = std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Boxd>(size.x(), size.y(), size.z()));
    object->setTranslation(0.5 * (boxes[i].lo + boxes[i].hi));
    object->computeAABB();
    // User data = index + 1, so the query object (user data null) is told apart.
    object->setUserData(reinterpret_cast<void*>(static_cast<std::intptr_t>(i + 1)));
    registered.push_back(object.get());
    impl_->objects.push_back(std::move(object));
  }
  impl_->manager.registerObjects(registered);
  impl_->manager.setup();
}

FclAabbTree::~FclAabbTree() = default;
FclAabbTree::FclAabbTree(FclAabbTree&&) noexcept = default;
FclAabbTree& FclAabbTree::operator=(FclAabbTree&&) noexcept = default;

bool FclAabbTree::QueryImpl(const Aabb& query, double margin, bool (*visit)(void*, int), void* context) {
  impl_->query.SetBox(query.lo.array() - margin, query.hi.array() + margin);
  QueryContext q{visit, context};
  impl_->manager.collide(&impl_->query, &q, &Callback);
  return q.stopped;
}

}  // namespace kaboum::geometry
