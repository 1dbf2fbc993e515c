#pragma once
/// @file
/// The contingent planning instances under ../shared/data/contingent (CLG / Contingent-FF
/// benchmark files): every folder `<suite>/<instance>/` holding `d.pddl` and `p.pddl` is
/// one instance, with `hidden.pddl` (the true hidden states) when present; a second pair
/// `d2.pddl` / `p2.pddl` in the same folder is a second instance `<instance>-2`.

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/testing/data.h"

namespace kaboum::testing {

struct ContingentInstance {
  std::string name;  ///< "clg/doors5", "clg/medpks010-2"
  std::filesystem::path domain, problem;
  std::filesystem::path hidden;  ///< empty if the instance has no hidden-state file
};

/// GoogleTest prints an instance parameter by its name.
inline void PrintTo(const ContingentInstance& instance, std::ostream* os) { *os << instance.name; }

/// Every instance, sorted by name; empty when the shared data is absent.
inline std::vector<ContingentInstance> ContingentInstances() {
  std::vector<ContingentInstance> out;
  const std::filesystem::path root = SharedData("contingent");
  if (root.empty()) return out;
  std::error_code ec;
  for (const auto& suite : std::filesystem::directory_iterator(root, ec)) {
    if (!suite.is_directory()) continue;
    for (const auto& dir : std::filesystem::directory_iterator(suite.path(), ec)) {
      if (!dir.is_directory()) continue;
      const auto& d = dir.path();
      const std::string base = suite.path().filename().string() + "/" + d.filename().string();
      for (const auto& [suffix, tag] : {std::pair<std::string, std::string>{"", ""}, {"2", "-2"}}) {
        if (!std::filesystem::exists(d / ("d" + suffix + ".pddl")) ||
            !std::filesystem::exists(d / ("p" + suffix + ".pddl")))
          continue;
        ContingentInstance i{base + tag, d / ("d" + suffix + ".pddl"), d / ("p" + suffix + ".pddl"), {}};
        if (std::filesystem::exists(d / ("hidden" + suffix + ".pddl"))) i.hidden = d / ("hidden" + suffix + ".pddl");
        out.push_back(std::move(i));
      }
    }
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

/// For an instance whose search does not finish within a few seconds, or that the
/// planner cannot solve, the expansion budget its tests give the search (they then check a
/// plan only if one is found) and why; {0, ""} for every other instance.
inline std::pair<std::uint64_t, std::string> ContingentSearchBudget(const std::string& name) {
  (void)name;
  return {0, ""};
}

inline std::uint64_t ContingentSearchBound(const std::string& name) { return ContingentSearchBudget(name).first; }

/// `name` as a GoogleTest parameter name: letters and digits kept, anything else '_'.
inline std::string TestNameOf(const std::string& name) {
  std::string out = name;
  for (char& c : out)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return out;
}

}  // namespace kaboum::testing
