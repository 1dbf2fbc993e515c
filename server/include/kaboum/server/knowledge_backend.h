#pragma once
/// @file
/// The knowledge-level planner (kaboum::planner) as kaboumd's PlannerBackend. On a fact
/// scene each domain extern is bound to the scene's fact table of the same name (true iff
/// the argument tuple is listed; for term-valued externs a row is [args..., value]); on a
/// TAMP scene (tamp_backend.h) the generic robotics externs answer from the scene's
/// tamp::World, and the outcome carries the request's geometry counters and the motions
/// of the plan. extern* results are memoised in one planner::ExternCache per scene
/// (Scene::extern_cache_key), shared by every request on that scene and persisted in the
/// state folder, so predicate answers survive restarts (except the stateful TAMP externs'
/// of state_map.h, whose symbols belong to one process's StateMap).
/// Replan() progresses the task through the executed steps (planner::ProgressTask: actions
/// and observed outcomes, contradicting observations revise the knowledge) and plans from
/// the knowledge state reached.
/// Plans are validated (planner::ValidatePlan) unless the request disables it, and
/// converted to the protocol plan-tree form (a sensing action followed by its branch node
/// becomes one "sense" node).

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "kaboum/server/planner_backend.h"

namespace kaboum::planner {
class ExternCache;
struct PlanTree;
}  // namespace kaboum::planner

namespace kaboum::server {

/// Converts a planner plan to the protocol JSON tree (shared subtrees are expanded; node
/// ids are "n<index>" with a suffix for repeated visits).
nlohmann::json PlanTreeToProtocol(const planner::PlanTree& plan);

class KnowledgeBackend final : public PlannerBackend {
 public:
  /// `cache_dir` empty: extern* caches live in memory only.
  explicit KnowledgeBackend(std::filesystem::path cache_dir = {});
  PlanOutcome Plan(const PlanJob& job, std::stop_token stop) override;
  PlanOutcome Replan(const PlanJob& job, const std::vector<ExecutedStep>& history,
                     const std::string& failed_action, std::stop_token stop) override;
  std::string name() const override { return "knowledge"; }

 private:
  std::filesystem::path cache_dir_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<planner::ExternCache>> caches_;

  // `tamp`: drop the stateful TAMP externs' entries (their symbols live in one process).
  std::shared_ptr<planner::ExternCache> CacheFor(const std::string& scene_hash, bool tamp);
  void Persist(const std::string& scene_hash, const planner::ExternCache& cache, bool tamp);
  // Plan (history null) or replan from the state after `history`.
  PlanOutcome Run(const PlanJob& job, const std::vector<ExecutedStep>* history, std::stop_token stop);
};

}  // namespace kaboum::server
