#include "kaboum/tamp/collision.h"

#include <cmath>
#include <memory>

#include <ccd/ccd.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>

namespace kaboum::tamp {
namespace {

constexpr int kPrismSides = 16;

void Support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto& body = *static_cast<const ConvexBody*>(obj);
  const Eigen::Vector3d d(dir->v[0], dir->v[1], dir->v[2]);
  double best = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d arg = body.points.front();
  for (const auto& p : body.points) {
    const double s = p.dot(d);
    if (s > best) {
      best = s;
      arg = p;
    }
  }
  const double n = d.norm();
  if (n > 0 && body.radius > 0) arg += (body.radius / n) * d;
  ccdVec3Set(out, arg.x(), arg.y(), arg.z());
}

void Center(const void* obj, ccd_vec3_t* out) {
  const auto& body = *static_cast<const ConvexBody*>(obj);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : body.points) c += p;
  c /= static_cast<double>(body.points.size());
  ccdVec3Set(out, c.x(), c.y(), c.z());
}

std::shared_ptr<fcl::CollisionGeometryd> FclShape(const Shape& s) {
  switch (s.kind) {
    case Shape::Kind::kBox: return std::make_shared<fcl::Boxd>(s.size.x(), s.size.y(), s.size.z());
    case Shape::Kind::kCylinder: return std::make_shared<fcl::Cylinderd>(s.radius, s.length);
    case Shape::Kind::kSphere: return std::make_shared<fcl::Sphered>(s.radius);
  }
  return nullptr;
}

}  // namespace

void ConvexBody::UpdateBounds() {
  aabb_min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  aabb_max = -aabb_min;
  for (const auto& p : points) {
    aabb_min = aabb_min.cwiseMin(p);
    aabb_max = aabb_max.cwiseMax(p);
  }
  aabb_min.array() -= radius;
  aabb_max.array() += radius;
}

ConvexBody BoundingBody(const Shape& shape, const Pose& X_WS) {
  ConvexBody body;
  switch (shape.kind) {
    case Shape::Kind::kBox: {
      const Eigen::Vector3d h = 0.5 * shape.size;
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3d c((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                (i & 4) ? h.z() : -h.z());
        body.points.push_back(X_WS * c);
      }
      break;
    }
    case Shape::Kind::kCylinder: {
      // Circumscribed prism: polygon vertices at radius r / cos(π / N) enclose the circle.
      const double R = shape.radius / std::cos(M_PI / kPrismSides);
      for (int i = 0; i < kPrismSides; ++i) {
        const double a = 2.0 * M_PI * i / kPrismSides;
        for (double z : {-0.5 * shape.length, 0.5 * shape.length})
          body.points.push_back(X_WS * Eigen::Vector3d(R * std::cos(a), R * std::sin(a), z));
      }
      break;
    }
    case Shape::Kind::kSphere:
      body.points.push_back(X_WS.translation());
      body.radius = shape.radius;
      break;
  }
  body.UpdateBounds();
  return body;
}

ConvexBody HullOf(const ConvexBody& a, const ConvexBody& b, double enlarge) {
  ConvexBody h;
  h.points = a.points;
  h.points.insert(h.points.end(), b.points.begin(), b.points.end());
  h.radius = std::max(a.radius, b.radius) + enlarge;
  h.UpdateBounds();
  return h;
}

bool BodiesIntersect(const ConvexBody& a, const ConvexBody& b) {
  if ((a.aabb_max.array() < b.aabb_min.array()).any() ||
      (b.aabb_max.array() < a.aabb_min.array()).any())
    return false;
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = Support;
  ccd.support2 = Support;
  ccd.center1 = Center;
  ccd.center2 = Center;
  ccd.max_iterations = 200;
  // MPR is robust for touching/degenerate (flat) hulls; GJK in libccd may misreport those.
  return ccdMPRIntersect(&a, &b, &ccd) != 0;
}

bool ExactShapesCollide(const Shape& a, const Pose& X_WA, const Shape& b, const Pose& X_WB) {
  const auto ga = FclShape(a);
  const auto gb = FclShape(b);
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(ga.get(), fcl::Transform3d(X_WA.matrix()), gb.get(),
               fcl::Transform3d(X_WB.matrix()), request, result);
  return result.isCollision();
}

bool InsideRegion(const Shape& inner, const Pose& X_WI, const RegionSpec& region, double trim) {
  const ConvexBody body = BoundingBody(inner, X_WI);
  const Eigen::Vector3d half = 0.5 * region.size - Eigen::Vector3d::Constant(trim + body.radius);
  if ((half.array() < 0).any()) return false;
  const Pose X_RW = region.X_WR.inverse();
  for (const auto& p : body.points) {
    const Eigen::Vector3d r = X_RW * p;
    if ((r.cwiseAbs().array() > half.array()).any()) return false;
  }
  return true;
}

}  // namespace kaboum::tamp
