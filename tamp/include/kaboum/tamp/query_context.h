#pragma once
/// @file
/// The geometry counters of the paper's table columns, the record of the structured
/// failures a request's externs found, and the per-request QueryContext that owns both.

#include <cstddef>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/tamp/failure.h"
#include "kaboum/tamp/motion.h"

namespace kaboum::tamp {

/// Counters for the paper's table columns (seconds are wall-clock).
struct GeometryStats {
  long ik_calls = 0;
  double ik_seconds = 0;
  long path_calls = 0;
  double path_seconds = 0;
  double sweep_seconds = 0;
  long convex_bodies = 0;
  long collision_checks = 0;
  long positive_checks = 0;
  double collision_seconds = 0;
  double preprocessing_seconds = 0;
  /// Answers served from the caches (grasp IK, swept volumes, predicate results).
  long grasp_cache_hits = 0;
  long sweep_cache_hits = 0;
  long predicate_cache_hits = 0;
  /// Sampling-based transits planned (PlanTransit runs, direct ones included) and served
  /// from the transit cache.
  long transit_plans = 0;
  long transit_cache_hits = 0;
};

/// One failure an extern found while answering a call: why a motion the call asks about
/// cannot be made. A collision's explanation (link, body, waypoint) costs far more than the
/// check, so an extern records the colliding motion and what it was checked against, and
/// the explanation is made when the record is read (ExplainNoPlan, scenario.h).
struct RecordedFailure {
  MotionFailure failure;
  /// A motion that collides, still to be explained (then `failure` is its kCollision
  /// failure without link and body).
  std::optional<Motion> collided;
  /// Besides the statics and the other robots at home, the objects `collided` was checked
  /// against (name, type and pose).
  std::vector<std::pair<std::string, PlacedObject>> objects;
};

/// The failures of one request's extern calls, in the order the calls were first made,
/// each call once (at most kMaxCalls calls). A call the planner's extern* cache answered
/// (computed by an earlier request sharing the cache) with an answer that may mean a
/// failure is noted unresolved; ExplainNoPlan asks the externs again for those
/// (ResolveExternFailures, externs.h).
class FailureRecord {
 public:
  /// Bound on the calls kept (memory): a search that asks more keeps the first ones.
  static constexpr std::size_t kMaxCalls = 4096;

  struct Call {
    std::string name;               ///< the extern, e.g. "canTransfer"
    std::vector<std::string> args;  ///< its arguments
    bool resolved = false;          ///< `failures` is what the extern found
    std::vector<RecordedFailure> failures;
    /// "canTransfer(bottle0, binA)".
    std::string Text() const;
  };

  /// What the extern found for name(args): the call is resolved with `failures` (nothing
  /// if it was resolved already: an uncached extern runs at every call).
  void Add(const std::string& name, std::span<const std::string> args,
           std::vector<RecordedFailure> failures);
  /// Notes name(args), answered without running the extern, as unresolved (nothing if the
  /// call is known already).
  void Note(const std::string& name, std::span<const std::string> args);

  const std::vector<Call>& calls() const { return calls_; }
  std::vector<Call>& calls() { return calls_; }
  bool empty() const { return calls_.empty(); }

 private:
  Call* Find(const std::string& name, std::span<const std::string> args);
  std::vector<Call> calls_;
  std::map<std::pair<std::string, std::vector<std::string>>, std::size_t> index_;
};

/// One request's view of the geometry: what the queries made through a World bound to it
/// (World(const World&, QueryContext&)) computed or found in the scene's WorldCache, and
/// what its externs found cannot be done. The World adds to `stats` field by field while it
/// answers; the WorldCache keeps the totals of every request. Written by the thread that
/// runs the request: one context is used by one thread at a time, and read once the
/// request's queries are done.
struct QueryContext {
  GeometryStats stats;
  FailureRecord failures;
};

}  // namespace kaboum::tamp
