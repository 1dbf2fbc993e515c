#pragma once
// Helpers shared by the planner unit tests.

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "kaboum/planner/planner.h"
#include "kaboum/testing/data.h"

namespace kaboum::planner::testing {

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

/// Loads data/domains/<domain>.kab and data/domains/<problem>.kab.
inline Task LoadDomainTask(const std::string& domain, const std::string& problem) {
  const auto dir = kaboum::testing::SourceDir() / "data" / "domains";
  return LoadTask((dir / (domain + ".kab")).string(), (dir / (problem + ".kab")).string());
}

/// Plans and validates; fails the test (with the validator's message) if either fails.
inline PlanResult PlanAndValidate(const Task& task, const ExternRegistry& externs,
                                  SearchOptions options = {}) {
  if (!std::isfinite(options.time_limit)) options.time_limit = 30.0;
  PlanResult r = Plan(task, externs, options);
  if (r.status == PlanStatus::kSolved) {
    const ValidationResult v = ValidatePlan(task, r.plan, externs);
    EXPECT_TRUE(v.valid) << v.error << "\n" << PlanTreeToText(r.plan);
  }
  return r;
}

/// The STACKED n task generated in code: blocks b1..b(n-1) stacked on `left` (b1 at the
/// bottom), the new block g on `centre`; goal: b1 on g, b(i+1) on b(i).
inline Task StackedTask(int n) {
  const auto dir = kaboum::testing::SourceDir() / "data" / "domains";
  const std::string domain_text = ReadText(dir / "stacked.kab");
  std::ostringstream p;
  p << "problem stacked" << n << " for stacked\n  objects: ";
  for (int i = 1; i < n; ++i) p << "b" << i << ", ";
  p << "g : block\n  left, centre, right : location\n  init: add(Kf, handEmpty), add(Kf, on(b1, left))";
  for (int i = 2; i < n; ++i) p << ", add(Kf, on(b" << i << ", b" << (i - 1) << "))";
  p << ", add(Kf, on(g, centre)), add(Kf, clear(b" << (n - 1) << ")), add(Kf, clear(g)), add(Kf, clear(right))\n";
  p << "  goal: K(on(b1, g))";
  for (int i = 2; i < n; ++i) p << " & K(on(b" << i << ", b" << (i - 1) << "))";
  p << "\nend\n";
  return ParseTask(domain_text, "stacked.kab", p.str(), "stacked_generated.kab");
}

}  // namespace kaboum::planner::testing
