#pragma once
/// @file
/// The daemon's planning pipeline, run by each worker thread on the requests it takes from
/// the RequestTable, in four steps:
///  1. resolve the scene (inline text or an uploaded hash, through the SceneStore; a bad or
///     unknown scene rejects the request with "bad_scene"),
///  2. run the backend (Plan, or Replan from the executed history) under the request's
///     time limit and stop token,
///  3. map its outcome to the request's state (cancelled, time_limit, no_plan, bad input;
///     a shutdown leaves the request journaled to resume on restart),
///  4. publish the plan (validated, node ids prefixed per epoch when replanned, split into
///     branches): the result, then either success or the root branch to the executor.
/// It also ends an execution: the executor's "__end__" step succeeds only if the backend
/// verifies the task's goal in the world the executor reports.
///
/// Ownership: every field of an entry is read and written under the table's lock; the lock
/// is released only around the scene lookup, the backend call and the goal verification,
/// which work on copies (the request and its options are immutable once accepted).
/// Thread safety: Run, Process and FinishExecution may be called from several threads.

#include "kaboum/protocol/messages.h"
#include "kaboum/server/planner_backend.h"
#include "kaboum/server/request_table.h"
#include "kaboum/server/scene_store.h"

namespace kaboum::server {

class PlanningWorker {
 public:
  /// Every argument must outlive the worker.
  PlanningWorker(RequestTable& table, RequestSink& sink, PlannerBackend& backend,
                 SceneStore& scenes);

  /// One worker thread's body: takes requests from the table and processes them until the
  /// table stops. A request whose processing throws fails with reason "internal".
  void Run();
  /// Plans (or replans) one request taken from the table.
  void Process(RequestEntry& e);
  /// The executor's ExecutionStatus; only its "__end__" step of an executing request
  /// matters: a failed one fails the request ("execution_failed"), a succeeded one
  /// succeeds it if the goal is verified in the reported world.
  void FinishExecution(const protocol::ExecutionStatus& status);

 private:
  RequestTable& table_;
  RequestSink& sink_;
  PlannerBackend& backend_;
  SceneStore& scenes_;
};

}  // namespace kaboum::server
