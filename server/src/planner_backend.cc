#include "kaboum/server/planner_backend.h"

#include <set>

#include "kaboum/common/error.h"

namespace kaboum::server {

RequestOptions ParseRequestOptions(const std::string& text) {
  RequestOptions o;
  if (text.empty()) return o;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for "1e999"
    throw InvalidArgument(std::string("options: invalid JSON: ") + e.what());
  }
  if (!j.is_object()) throw InvalidArgument("options: expected a JSON object, got " + j.dump());
  static const std::set<std::string> kKeys = {"search",         "epsilon", "time_limit_s",
                                              "max_expansions", "max_memory_bytes", "execute", "validate"};
  for (const auto& [k, v] : j.items()) {
    if (!kKeys.count(k)) throw InvalidArgument("options: unknown key '" + k + "'");
  }
  // Counts must be JSON unsigned integers: converting a float such as 2e54 (or a negative
  // number) to an unsigned type is undefined / wraps (found by request_decode_fuzz).
  for (const char* key : {"max_expansions", "max_memory_bytes"}) {
    if (j.contains(key) && !j[key].is_number_unsigned()) {
      throw InvalidArgument(std::string("options: ") + key + " " + j[key].dump().substr(0, 40) +
                            ", expected a non-negative integer");
    }
  }
  try {
    o.search = j.value("search", o.search);
    o.epsilon = j.value("epsilon", o.epsilon);
    o.time_limit_s = j.value("time_limit_s", o.time_limit_s);
    o.max_expansions = j.value("max_expansions", o.max_expansions);
    o.max_memory_bytes = j.value("max_memory_bytes", o.max_memory_bytes);
    o.execute = j.value("execute", o.execute);
    o.validate = j.value("validate", o.validate);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument(std::string("options: ") + e.what());
  }
  static const std::set<std::string> kSearch = {"bfs", "dfs", "ids", "gbfs", "astar"};
  if (!kSearch.count(o.search)) {
    throw InvalidArgument("options: search '" + o.search + "', expected bfs|dfs|ids|gbfs|astar");
  }
  if (!(o.epsilon > 0.0)) {
    throw InvalidArgument("options: epsilon " + std::to_string(o.epsilon) + ", expected > 0");
  }
  if (!(o.time_limit_s >= 0.0)) {
    throw InvalidArgument("options: time_limit_s " + std::to_string(o.time_limit_s) +
                          ", expected > 0");
  }
  return o;
}

PlanOutcome PlannerBackend::Replan(const PlanJob&, const std::vector<ExecutedStep>&,
                                   const std::string&,
                                   std::stop_token /*stop*/) {  // NOLINT(performance-unnecessary-value-param): the interface takes it by value
  PlanOutcome out;
  out.status = PlanOutcome::Status::kNoPlan;
  out.reason = std::string(protocol::reason::kExecutionFailed);
  out.message = "replanning not supported by backend " + name();
  return out;
}

GoalVerification PlannerBackend::VerifyGoal(const PlanJob&, const std::vector<ExecutedStep>&, const nlohmann::json&) {
  GoalVerification out;
  out.message = "backend " + name() + " cannot verify goals";
  return out;
}

}  // namespace kaboum::server
