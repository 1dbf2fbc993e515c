#include "kaboum/protocol/plan_tree.h"

#include <set>
#include <sstream>

#include "kaboum/common/error.h"

namespace kaboum::protocol {
namespace {

using nlohmann::json;

void ValidateNode(const json& node, std::set<std::string>& ids, std::size_t depth) {
  if (depth > 10000) throw InvalidArgument("plan tree: deeper than 10000 nodes");
  if (!node.is_object()) {
    throw InvalidArgument("plan tree: expected a node object, got '" + node.dump() + "'");
  }
  if (!node.contains("id") || !node["id"].is_string() || node["id"].get<std::string>().empty()) {
    throw InvalidArgument("plan tree: node without a string 'id': " + node.dump().substr(0, 200));
  }
  const std::string id = node["id"];
  if (!ids.insert(id).second) throw InvalidArgument("plan tree: duplicate node id '" + id + "'");
  const std::string kind = node.value("kind", "");
  if (kind == "goal") return;
  if (kind != "action" && kind != "sense") {
    throw InvalidArgument("plan tree: node '" + id + "' has kind '" + kind +
                          "', expected action, sense or goal");
  }
  if (!node.contains("action") || !node["action"].is_string() ||
      node["action"].get<std::string>().empty()) {
    throw InvalidArgument("plan tree: node '" + id + "' has no action name");
  }
  if (node.contains("args") && !node["args"].is_array()) {
    throw InvalidArgument("plan tree: node '" + id + "' args is not an array");
  }
  if (kind == "action") {
    if (!node.contains("next")) {
      throw InvalidArgument("plan tree: action node '" + id + "' has no 'next'");
    }
    ValidateNode(node["next"], ids, depth + 1);
    return;
  }
  if (!node.contains("branches") || !node["branches"].is_object() ||
      node["branches"].empty()) {
    throw InvalidArgument("plan tree: sensing node '" + id +
                          "' needs branches {\"true\": ..., \"false\": ...}");
  }
  for (const auto& [outcome, child] : node["branches"].items()) {
    ValidateNode(child, ids, depth + 1);
  }
}

json StepOf(const json& node) {
  json step = {{"node", node["id"]}, {"action", node["action"]},
               {"args", node.value("args", json::array())}};
  if (node.contains("sensed")) step["sensed"] = node["sensed"];
  return step;
}

// Appends the branch starting at `node` (and, recursively, the branches after it) to out;
// returns the id of the branch it created.
std::uint32_t Split(const json& node, std::vector<json>& out) {
  const auto my_id = static_cast<std::uint32_t>(out.size());
  out.push_back(json{{"branch_id", my_id}, {"steps", json::array()}, {"sense", nullptr}});
  const json* at = &node;
  json steps = json::array();
  while (true) {
    const std::string kind = (*at)["kind"];
    if (kind == "goal") break;
    if (kind == "action") {
      steps.push_back(StepOf(*at));
      at = &(*at)["next"];
      continue;
    }
    json sense = StepOf(*at);
    sense["outcomes"] = json::object();
    // "true" before "false", then any other outcomes (Kv values) in key order.
    std::vector<std::string> order;
    for (const char* o : {"true", "false"}) {
      if ((*at)["branches"].contains(o)) order.push_back(o);
    }
    for (const auto& [o, child] : (*at)["branches"].items()) {
      if (o != "true" && o != "false") order.push_back(o);
    }
    for (const auto& o : order) sense["outcomes"][o] = Split((*at)["branches"][o], out);
    out[my_id]["sense"] = sense;
    break;
  }
  out[my_id]["steps"] = steps;
  return my_id;
}

void Render(const json& node, int indent, std::ostringstream& out) {
  const std::string pad(static_cast<std::size_t>(indent) * 2, ' ');
  const json* at = &node;
  while (true) {
    const std::string kind = (*at)["kind"];
    if (kind == "goal") {
      out << pad << "• goal\n";
      return;
    }
    if (kind == "action") {
      out << pad << "- " << StepLabel(*at) << "\n";
      at = &(*at)["next"];
      continue;
    }
    out << pad << "? " << StepLabel(*at);
    if (at->contains("sensed")) out << "  senses " << (*at)["sensed"].get<std::string>();
    out << "\n";
    std::vector<std::string> order;
    for (const char* o : {"true", "false"}) {
      if ((*at)["branches"].contains(o)) order.push_back(o);
    }
    for (const auto& [o, child] : (*at)["branches"].items()) {
      if (o != "true" && o != "false") order.push_back(o);
    }
    for (const auto& outcome : order) {
      out << pad << "  [" << outcome << "]\n";
      Render((*at)["branches"][outcome], indent + 2, out);
    }
    return;
  }
}

void Stats(const json& node, std::size_t depth, PlanTreeStats& s) {
  s.depth = std::max(s.depth, depth);
  const std::string kind = node["kind"];
  if (kind == "goal") {
    ++s.leaves;
  } else if (kind == "action") {
    ++s.actions;
    Stats(node["next"], depth + 1, s);
  } else {
    ++s.sensing;
    for (const auto& [outcome, child] : node["branches"].items()) Stats(child, depth + 1, s);
  }
}

}  // namespace

void ValidatePlanTree(const json& tree) {
  std::set<std::string> ids;
  ValidateNode(tree, ids, 0);
}

std::vector<json> SplitIntoBranches(const json& tree) {
  std::vector<json> out;
  Split(tree, out);
  return out;
}

std::string StepLabel(const json& step) {
  std::string label = step.value("action", "");
  label += "(";
  bool first = true;
  for (const auto& a : step.value("args", json::array())) {
    if (!first) label += ",";
    label += a.is_string() ? a.get<std::string>() : a.dump();
    first = false;
  }
  return label + ")";
}

std::string RenderPlanTree(const json& tree) {
  std::ostringstream out;
  Render(tree, 0, out);
  return out.str();
}

PlanTreeStats ComputePlanTreeStats(const json& tree) {
  PlanTreeStats s;
  Stats(tree, 0, s);
  return s;
}

}  // namespace kaboum::protocol
