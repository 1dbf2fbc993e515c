#pragma once
/// @file
/// The geometry counters of the paper's table columns, and the per-request QueryContext
/// that owns one request's counters.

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

/// One request's view of the geometry: what the queries made through a World bound to it
/// (World(const World&, QueryContext&)) computed or found in the scene's WorldCache. The
/// World adds to `stats` field by field while it answers; the WorldCache keeps the totals
/// of every request. Written by the thread that runs the request: one context is used by
/// one thread at a time, and read once the request's queries are done.
struct QueryContext {
  GeometryStats stats;
};

}  // namespace kaboum::tamp
