#include "kaboum/geometry/broad_phase.h"

#include <algorithm>

namespace kaboum::geometry {

BoundingSphere ComputeBoundingSphere(const ConvexPolytope& polytope) {
  BoundingSphere s;
  if (polytope.vertices.empty()) return s;
  Aabb box;
  for (const Eigen::Vector3d& v : polytope.vertices) box.Extend({v, v});
  s.center = 0.5 * (box.lo + box.hi);
  for (const Eigen::Vector3d& v : polytope.vertices) s.radius = std::max(s.radius, (v - s.center).norm());
  s.radius *= 1.0 + 1e-12;  // guard the round-off of the norm
  return s;
}

AabbTree::AabbTree(const std::vector<Aabb>& boxes) {
  leaf_index_.resize(boxes.size());
  for (std::size_t i = 0; i < boxes.size(); ++i) leaf_index_[i] = static_cast<int>(i);
  if (boxes.empty()) return;
  nodes_.reserve(2 * boxes.size());
  nodes_.emplace_back();
  Build(boxes, 0, static_cast<int>(boxes.size()), 0);
  leaf_boxes_.reserve(boxes.size());
  for (int i : leaf_index_) leaf_boxes_.push_back(boxes[i]);
}

int AabbTree::Build(const std::vector<Aabb>& boxes, int begin, int end, int node) {
  Aabb box;
  for (int i = begin; i < end; ++i) box.Extend(boxes[leaf_index_[i]]);
  nodes_[node].box = box;
  if (end - begin <= 2) {
    nodes_[node].first = begin;
    nodes_[node].count = end - begin;
    return node;
  }
  int axis = 0;
  (box.hi - box.lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(leaf_index_.begin() + begin, leaf_index_.begin() + mid, leaf_index_.begin() + end,
                   [&](int a, int b) {
                     return boxes[a].lo[axis] + boxes[a].hi[axis] < boxes[b].lo[axis] + boxes[b].hi[axis];
                   });
  const int left = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  nodes_.emplace_back();
  nodes_[node].first = left;
  nodes_[node].count = 0;
  Build(boxes, begin, mid, left);
  Build(boxes, mid, end, left + 1);
  return node;
}

}  // namespace kaboum::geometry
