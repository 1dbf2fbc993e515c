#pragma once
// Helpers shared by the robot, predicate and swept-volume tests: loading the test robots
// with their decompositions cached in the build tree (so each ctest process, and every
// later run, reuses them), and seeded random configurations.
#include <filesystem>
#include <random>
#include <string>

#include "kaboum/geometry/robot_model.h"
#include "kaboum/geometry/urdf_loader.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry::testing_internal {

/// The decomposition cache of the tests: <build>/test-cache.
inline std::filesystem::path TestCacheDir() { return kaboum::testing::BinaryDir() / "test-cache"; }

/// Loads `urdf` with the default link model (decomposition at kDefaultLinkEpsilon) through
/// the test cache, or with `decomposition_epsilon` if given (0: one hull per mesh).
inline RobotModel LoadTestRobot(const std::filesystem::path& urdf, const std::string& tool_link = "",
                                double decomposition_epsilon = kDefaultLinkEpsilon) {
  UrdfLoadOptions options;
  options.tool_link = tool_link;
  options.decomposition_epsilon = decomposition_epsilon;
  options.cache_directory = TestCacheDir();
  return LoadUrdf(urdf, options);
}

/// The committed UR-like arm with one non-convex mesh per link (data/robots/ur_like_mesh).
inline std::filesystem::path UrLikeMeshUrdf() {
  return kaboum::testing::SourceDir() / "data/robots/ur_like_mesh/ur_like_mesh.urdf";
}

/// A configuration drawn uniformly from the model's sampling box.
inline Eigen::VectorXd RandomConfiguration(const RobotModel& m, std::mt19937& rng) {
  Eigen::VectorXd q(m.num_dofs());
  for (int d = 0; d < m.num_dofs(); ++d)
    q[d] = std::uniform_real_distribution<double>(m.SamplingLower()[d], m.SamplingUpper()[d])(rng);
  return q;
}

}  // namespace kaboum::geometry::testing_internal
