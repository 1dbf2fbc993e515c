#pragma once
/// @file
/// The memo tables of one scene's geometry queries, shared by every request on the scene.
///
/// Four tables, each keyed by a QuantisedKey (quantised_key.h, 1e-9 rad / m) of the query's
/// arguments: grasp IK solutions (per robot, object type and pose), bounding swept volumes
/// (per motion), predicate answers (per motion and what it is checked against) and
/// sampling-based transits (per TransitQuery and options). Each RNG seed (IK restarts,
/// transit samplers) is derived from the key's hash and every answer is computed from the
/// query's real values, so an answer does not depend on which of two equal queries came
/// first, nor on which request asked. The cache also keeps the totals of the geometry
/// counters of every request (QueryContext keeps one request's).
///
/// Thread safety: every member is safe to call from several threads at once. One mutex
/// guards the tables and the totals; it is held only to look up or store an answer, never
/// while one is computed (two threads asking the same new query both compute it; the
/// answers are equal, the second store replaces the first).

#include <cstddef>
#include <memory>

#include "kaboum/tamp/query_context.h"

namespace kaboum::tamp {

class WorldCache {
 public:
  WorldCache();
  ~WorldCache();
  WorldCache(const WorldCache&) = delete;
  WorldCache& operator=(const WorldCache&) = delete;

  /// The counters of every request since construction or ResetStats().
  GeometryStats stats() const;
  /// Zeroes the counters but preprocessing_seconds.
  void ResetStats();
  /// Distinct geometric states (grasp / placement configurations) computed so far.
  std::size_t num_geometric_states() const;

  /// The tables themselves (defined in tamp/src/world_internal.h, for the motion and check
  /// functions).
  struct Tables;
  Tables& tables() const { return *tables_; }

 private:
  std::unique_ptr<Tables> tables_;
};

}  // namespace kaboum::tamp
