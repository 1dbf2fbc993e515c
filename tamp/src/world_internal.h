#pragma once
// What the World's sources share: the WorldCache's tables, counting into them and into
// the request's QueryContext, and the helpers the motion builders and checks both use.

#include <chrono>
#include <mutex>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "kaboum/common/clock.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp::internal {

using Clock = SteadyClock;

// A grasp's joint paths: approach q_pre … q_grasp, lift q_grasp … q_lift (dense Cartesian
// lines), and the object in the tool frame.
struct GraspSolution {
  std::vector<Eigen::VectorXd> approach, lift;
  Pose X_TO;
};

// Keyed by QuantisedKey (quantised_key.h): equal keys are the same geometry within 1e-9.
template <class V>
using KeyMap = std::unordered_map<QuantisedKey, V, QuantisedKeyHash>;

}  // namespace kaboum::tamp::internal

namespace kaboum::tamp {

struct WorldCache::Tables {
  mutable std::mutex mutex;  // guards everything below
  GeometryStats stats;       // every request's totals
  internal::KeyMap<Expected<internal::GraspSolution, MotionFailure>> grasp;
  internal::KeyMap<std::shared_ptr<const SweptVolume>> sweep;
  internal::KeyMap<bool> predicate;
  internal::KeyMap<std::shared_ptr<const Expected<Motion, TransitFailure>>> transit;
};

}  // namespace kaboum::tamp

namespace kaboum::tamp::internal {

// The cache's tables of `world`.
inline WorldCache::Tables& TablesOf(const World& world) { return world.cache().tables(); }

// Adds `value` to the cache's totals and to the world's QueryContext, if any. Call with the
// tables' mutex held.
template <class T>
void Count(const World& world, T GeometryStats::*field, std::type_identity_t<T> value) {
  TablesOf(world).stats.*field += value;
  if (QueryContext* context = world.context()) context->stats.*field += value;
}

// The grasp of an object of `type` at X_WO by robot r (cached), or why there is none.
Expected<GraspSolution, MotionFailure> SolveGrasp(const World& world, int r,
                                                  const std::string& type, const Pose& X_WO);

// The robot, then per waypoint its configuration and the held object and support flag of
// the segment after it (self-delimiting: predicate keys append to it).
QuantisedKey MotionKey(const Motion& m);

// A failure with its fields.
MotionFailure Failure(MotionStage stage, MotionFailure::Kind kind, std::string robot,
                      std::string object, std::string message);

}  // namespace kaboum::tamp::internal
