#include "kaboum/tamp/world.h"

#include <cstdio>

#include "kaboum/common/error.h"
#include "kaboum/tamp/scene_check.h"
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
  model_ = std::make_shared<const WorldModel>(std::move(scene), options);
  cache_ = std::make_shared<WorldCache>();
  const Scene& s = model_->scene();
  // Every location must be reachable by some robot with some grasp of some object type.
  for (std::size_t i = 0; i < s.locations.size(); ++i) {
    const LocationSpec& l = s.locations[i];
    bool reachable = false;
    std::vector<MotionFailure> failures;
    for (int r = 0; r < num_robots() && !reachable; ++r) {
      for (const auto& grasp : s.robots[r].grasps) {
        const auto solved = internal::SolveGrasp(*this, r, grasp.object_type, l.X_WL);
        if (solved) {
          reachable = true;
          break;
        }
        failures.push_back(solved.error());
      }
    }
    if (reachable) continue;
    // The grasp that came nearest says how far to move the location.
    const MotionFailure* nearest = nullptr;
    std::string why;
    for (const auto& f : failures) {
      why += "; " + Describe(f);
      if (f.distance_m &&
          (!nearest || !nearest->distance_m || *f.distance_m < *nearest->distance_m))
        nearest = &f;
    }
    if (!nearest && !failures.empty()) nearest = &failures.front();
    SceneFinding finding;
    finding.check = "unreachable_location";
    finding.pointer = l.field.empty() ? "/locations/" + std::to_string(i) : l.field;
    finding.where = l.where;
    if (finding.where.file.empty()) finding.where.file = s.source.string();
    finding.message = "location \"" + l.name +
                      "\" is unreachable by every robot (no grasp of any object type works there" +
                      why + ")";
    if (nearest && nearest->distance_m && *nearest->distance_m > 0) {
      char metres[32];
      std::snprintf(metres, sizeof(metres), "%.3f", *nearest->distance_m);
      finding.suggestion =
          "move " + l.name + " at least " + metres + " m towards robot " + nearest->robot;
    } else {
      finding.suggestion =
          "move " + l.name + " within reach of a robot or add a grasp that works there";
    }
    if (nearest) finding.failure = *nearest;
    throw UnreachableLocation(std::move(finding), std::move(failures));
  }
  std::lock_guard lock(cache_->tables().mutex);
  cache_->tables().stats.preprocessing_seconds = SecondsSince(t0);
}

World::World(const World& shared, QueryContext& context)
    : model_(shared.model_), cache_(shared.cache_), context_(&context) {}

World::~World() = default;

}  // namespace kaboum::tamp
