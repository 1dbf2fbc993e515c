#pragma once
/// @file
/// Broad phase for the bounded predicates: axis-aligned boxes and a static AABB tree
/// (median split on the longest axis). Boxes are conservative (they contain their
/// shapes), so the broad phase can only drop pairs that cannot touch.

#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/pose.h"

namespace kaboum::geometry {

/// An axis-aligned box [lo, hi] (world frame, m).
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());

  /// Whether the boxes, each grown by `margin`/2 (i.e. gap ≤ margin), overlap.
  bool Overlaps(const Aabb& other, double margin = 0.0) const {
    return (lo.array() <= other.hi.array() + margin).all() &&
           (other.lo.array() <= hi.array() + margin).all();
  }
  void Extend(const Aabb& other) {
    lo = lo.cwiseMin(other.lo);
    hi = hi.cwiseMax(other.hi);
  }
};

/// A bounding sphere of a polytope in its own frame.
struct BoundingSphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

/// A sphere containing every vertex (centre of the vertex AABB). O(n).
BoundingSphere ComputeBoundingSphere(const ConvexPolytope& polytope);

/// The world box of `sphere` placed at X_WP, grown by `margin`.
inline Aabb SphereAabb(const BoundingSphere& sphere, const Pose& X_WP, double margin = 0.0) {
  const Eigen::Vector3d c = X_WP * sphere.center;
  const double r = sphere.radius + margin;
  return {c.array() - r, c.array() + r};
}

/// A static AABB tree over a fixed set of boxes. Immutable after construction; queries are
/// thread safe and do not allocate.
class AabbTree {
 public:
  AabbTree() = default;
  /// Builds the tree. O(n log n).
  explicit AabbTree(const std::vector<Aabb>& boxes);

  std::size_t size() const { return leaf_index_.size(); }
  /// The box enclosing everything (empty box when there are no leaves).
  Aabb bounds() const { return nodes_.empty() ? Aabb{} : nodes_[0].box; }

  /// Calls `visit(index)` for exactly the input boxes overlapping `query` (within `margin`);
  /// stops early and returns true as soon as `visit` returns true.
  template <typename Visit>
  bool Query(const Aabb& query, double margin, Visit&& visit) const {
    if (nodes_.empty()) return false;
    int stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = nodes_[stack[--top]];
      if (!node.box.Overlaps(query, margin)) continue;
      if (node.count > 0) {
        for (int k = node.first; k < node.first + node.count; ++k)
          if (leaf_boxes_[k].Overlaps(query, margin) && visit(leaf_index_[k])) return true;
      } else {
        stack[top++] = node.first;
        stack[top++] = node.first + 1;
      }
    }
    return false;
  }

 private:
  struct Node {
    Aabb box;
    int first = 0;  ///< leaf: first entry in leaf_index_; inner: left child (right = +1)
    int count = 0;  ///< leaf entry count; 0 for inner nodes
  };
  int Build(const std::vector<Aabb>& boxes, int begin, int end, int node);
  std::vector<Node> nodes_;
  std::vector<int> leaf_index_;
  std::vector<Aabb> leaf_boxes_;  ///< boxes in leaf_index_ order
};

}  // namespace kaboum::geometry
