#include "kaboum/tamp/world.h"

#include "kaboum/common/error.h"
#include "world_internal.h"

namespace kaboum::tamp {

using internal::Clock;

void AddHeld(QuantisedKey& key, const std::optional<Held>& held) {
  if (!held) {
    key.AddInt(0);
    return;
  }
  key.AddInt(1).Add(held->object_type).Add(held->X_TO);
}

WorldCache::WorldCache() : tables_(std::make_unique<Tables>()) {}
WorldCache::~WorldCache() = default;

GeometryStats WorldCache::stats() const {
  std::lock_guard lock(tables_->mutex);
  return tables_->stats;
}

void WorldCache::ResetStats() {
  std::lock_guard lock(tables_->mutex);
  const double pre = tables_->stats.preprocessing_seconds;
  tables_->stats = {};
  tables_->stats.preprocessing_seconds = pre;
}

std::size_t WorldCache::num_geometric_states() const {
  std::lock_guard lock(tables_->mutex);
  return tables_->grasp.size();
}

World::World(Scene scene, WorldOptions options) {
  const auto t0 = Clock::now();
  const std::string file = scene.source.string() + ": error: ";
  model_ = std::make_shared<const WorldModel>(std::move(scene), options);
  cache_ = std::make_shared<WorldCache>();
  const Scene& s = model_->scene();
  // Every location must be reachable by some robot with some grasp of some object type.
  for (std::size_t i = 0; i < s.locations.size(); ++i) {
    bool reachable = false;
    std::string why;
    for (int r = 0; r < num_robots() && !reachable; ++r) {
      for (const auto& grasp : s.robots[r].grasps) {
        const auto solved = internal::SolveGrasp(*this, r, grasp.object_type, s.locations[i].X_WL);
        if (solved) {
          reachable = true;
          break;
        }
        why += "; " + Describe(solved.error());
      }
    }
    if (!reachable)
      throw InvalidArgument(
          file + "/locations/" + std::to_string(i) + ": location \"" + s.locations[i].name +
          "\" is unreachable by every robot (no grasp of any object type works there" + why + ")");
  }
  std::lock_guard lock(cache_->tables().mutex);
  cache_->tables().stats.preprocessing_seconds = SecondsSince(t0);
}

World::World(const World& shared, QueryContext& context)
    : model_(shared.model_), cache_(shared.cache_), context_(&context) {}

World::~World() = default;

}  // namespace kaboum::tamp
