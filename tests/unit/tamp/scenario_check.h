#pragma once
// The check every scenario test shares: the scenario planned, every branch replayed
// exactly (FCL, dense) without collision with every grasp and placement reachable, and
// planner::ValidatePlan found every goal holding on every branch.
#include <gtest/gtest.h>

#include "kaboum/tamp/scenario.h"

namespace kaboum::tamp::testing_internal {

inline ::testing::AssertionResult PlannedAndValidated(const ScenarioReport& r) {
  if (!r.solved()) return ::testing::AssertionFailure() << "no plan: " << r.no_plan_reason;
  if (!r.replay.valid) return ::testing::AssertionFailure() << "exact replay failed: " << r.replay.error;
  if (!r.validation_error.empty())
    return ::testing::AssertionFailure() << "symbolic validation failed: " << r.validation_error;
  if (!r.validated || r.replay.branches != r.branches)
    return ::testing::AssertionFailure() << "replayed " << r.replay.branches << " of " << r.branches << " branches";
  return ::testing::AssertionSuccess();
}

}  // namespace kaboum::tamp::testing_internal
