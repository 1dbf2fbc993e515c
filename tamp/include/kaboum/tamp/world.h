#pragma once
/// @file
/// A World: one scene's immutable WorldModel (world_model.h), the WorldCache shared by
/// every request on it (world_cache.h), and optionally the QueryContext of the request
/// asking (query_context.h). The motion generation (motions.h) and motion checking
/// (motion_check.h) functions take a World:
///
///   auto world = std::make_shared<const World>(scene);  // per scene: preprocesses once
///   QueryContext request;                                // per request: its counters
///   const World mine(*world, request);                   // the same model and cache
///   const MotionResult pick = PickMotion(mine, 0, "cup", X_WO);
///   if (pick && !MotionCollides(mine, *pick, MotionCheckRequest::Environment())) ...
///
/// Motions assume every other robot rests at its home configuration (robots act one at a
/// time).
/// Thread safety: a World is immutable but for its cache, which is thread-safe; a World
/// bound to a QueryContext is used by the one thread that runs the request.

#include <memory>
#include <string>
#include <vector>

#include "kaboum/tamp/motion.h"
#include "kaboum/tamp/query_context.h"
#include "kaboum/tamp/world_cache.h"
#include "kaboum/tamp/world_model.h"

namespace kaboum::tamp {

/// A preprocessed scene, its shared cache, and the request that asks.
class World {
 public:
  /// Preprocesses the scene (WorldModel's constructor, its errors) with a new cache, and
  /// checks that every location is reachable: throws UnreachableLocation (scene_check.h, an
  /// InvalidArgument whose finding names "/locations/3/pose", its file:line:column and the
  /// nearest grasp's distance beyond the workspace) for a location no robot can reach with
  /// any of its grasps.
  explicit World(Scene scene, WorldOptions options = {});
  /// The same model and cache as `shared`, counting the geometry it is asked into
  /// `context` as well (which must outlive this World).
  World(const World& shared, QueryContext& context);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const WorldModel& model() const { return *model_; }
  WorldCache& cache() const { return *cache_; }
  /// The request this World counts into, or null.
  QueryContext* context() const { return context_; }

  const Scene& scene() const { return model_->scene(); }
  const WorldOptions& options() const { return model_->options(); }
  int num_robots() const { return model_->num_robots(); }
  /// The robot model (joint limits already narrowed by the scene's `limits`).
  const geometry::RobotModel& robot(int r) const { return model_->robot(r); }
  const Eigen::VectorXd& home(int r) const { return model_->home(r); }
  int FindRobot(const std::string& name) const { return model_->FindRobot(name); }
  const ObjectTypeSpec& type(const std::string& name) const {
    return scene().object_types.at(name);
  }
  /// The tool pose X_WT of robot `r` at q (world frame).
  Pose ToolPose(int r, const Eigen::VectorXd& q) const { return model_->ToolPose(r, q); }
  /// Link poses X_WL of robot `r` at q (world frame), indexed like robot(r).links().
  std::vector<Pose> LinkPoses(int r, const Eigen::VectorXd& q) const {
    return model_->LinkPoses(r, q);
  }

  /// The cache's counters (every request's), its ResetStats() and num_geometric_states().
  GeometryStats stats() const { return cache_->stats(); }
  void ResetStats() const { cache_->ResetStats(); }
  std::size_t num_geometric_states() const { return cache_->num_geometric_states(); }

 private:
  std::shared_ptr<const WorldModel> model_;
  std::shared_ptr<WorldCache> cache_;
  QueryContext* context_ = nullptr;
};

}  // namespace kaboum::tamp

// The functions over a World, so that including world.h gives the whole API.
#include "kaboum/tamp/motion_check.h"
#include "kaboum/tamp/motions.h"
