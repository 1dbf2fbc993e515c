#include "kaboum/geometry/broad_phase.h"

#include <algorithm>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "kaboum/geometry/exact_baseline.h"

namespace kaboum::geometry {
namespace {

std::vector<Aabb> RandomBoxes(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> c(-1, 1), h(0.0, 0.2);
  std::vector<Aabb> boxes;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d center(c(rng), c(rng), c(rng)), half(h(rng), h(rng), h(rng));
    boxes.push_back({center - half, center + half});
  }
  return boxes;
}

template <typename Tree>
std::vector<int> Candidates(Tree& tree, const Aabb& query, double margin) {
  std::vector<int> hits;
  tree.Query(query, margin, [&](int i) {
    hits.push_back(i);
    return false;
  });
  std::sort(hits.begin(), hits.end());
  return hits;
}

// Our static AABB tree and FCL's dynamic AABB tree report exactly the boxes a brute-force
// overlap test (the oracle) finds, with and without a margin, and both stop early on request.
TEST(BroadPhaseTest, AabbTreeAndFclTreeMatchBruteForce) {
  std::mt19937 rng(77);
  for (int n : {1, 7, 90, 600}) {
    const std::vector<Aabb> boxes = RandomBoxes(rng, n);
    const AabbTree ours(boxes);
    FclAabbTree fcl(boxes);
    for (int k = 0; k < 200; ++k) {
      const Aabb query = RandomBoxes(rng, 1)[0];
      const double margin = (k % 3 == 0) ? 0.05 : 0.0;
      std::vector<int> oracle;
      for (int i = 0; i < n; ++i)
        if ((query.lo.array() <= boxes[i].hi.array() + margin).all() &&
            (boxes[i].lo.array() <= query.hi.array() + margin).all())
          oracle.push_back(i);
      EXPECT_EQ(Candidates(ours, query, margin), oracle) << n << " " << k;
      EXPECT_EQ(Candidates(fcl, query, margin), oracle) << n << " " << k;
      if (!oracle.empty()) {
        int calls = 0;
        EXPECT_TRUE(fcl.Query(query, margin, [&](int) { return ++calls == 1; }));
        EXPECT_EQ(calls, 1);
        calls = 0;
        EXPECT_TRUE(ours.Query(query, margin, [&](int) { return ++calls == 1; }));
        EXPECT_EQ(calls, 1);
      }
    }
  }
}

}  // namespace
}  // namespace kaboum::geometry
