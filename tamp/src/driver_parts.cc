#include "kaboum/tamp/driver_parts.h"

#include <cctype>
#include <optional>

#include "kaboum/common/error.h"
#include "kaboum/tamp/action_motions.h"

namespace kaboum::tamp {
namespace {

using nlohmann::json;
using M = ActionBindingSpec::Motion;

json Xyz(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
std::vector<double> Joints(const Eigen::VectorXd& q) { return {q.data(), q.data() + q.size()}; }

// What the simulated driver will see when the parts run (simulated_driver.h): where each
// object lies (a location name, "" while gripped), which robot's gripper is closed on it,
// and the location each robot last moved to. The world itself is the GeometricState the
// action-semantics core carries along; this is only the executor's naming of it.
struct DriverView {
  std::vector<std::string> object_at;
  std::vector<int> gripped_by;
  std::vector<std::string> robot_at;
  bool broken = false;  // a motion could not be made or written: no more parts

  explicit DriverView(const World& world) {
    for (const auto& o : world.scene().objects)
      object_at.push_back(o.location.empty() ? o.name + "@start" : o.location);
    gripped_by.assign(object_at.size(), -1);
    for (const auto& r : world.scene().robots) robot_at.push_back(r.name + "@home");
  }
};

// Writes the parts of one certified motion: each part moves along the motion's waypoints
// (its "from" is the waypoint it starts at, the previous part's last) up to where the held
// object changes, then closes the gripper on `object` (where the view says it lies, or
// where the robot holding it is: a handover) or opens it at `release`; the last part ends
// at `end`.
void WriteMotion(json& parts, DriverView& v, const World& world, const Motion& m, int object,
                 const NamedPlace& release, const NamedPlace& end, bool drop) {
  const std::size_t n = m.waypoints.size();
  if (n < 2) return;
  const std::string robot = world.scene().robots[static_cast<std::size_t>(m.robot)].name;
  const std::string name =
      object >= 0 ? world.scene().objects[static_cast<std::size_t>(object)].name : "";
  const std::size_t o = static_cast<std::size_t>(std::max(object, 0));
  auto held = [&](std::size_t segment) {
    return segment < m.held.size() && m.held[segment].has_value();
  };
  if (held(0) && (object < 0 || v.gripped_by[o] != m.robot)) {
    // The motion starts holding the object (a transfer after its grasp): grip it first,
    // where it lies (the grasp motion ended at the object's location).
    if (object < 0 || v.gripped_by[o] >= 0 ||
        v.robot_at[static_cast<std::size_t>(m.robot)] != v.object_at[o]) {
      v.broken = true;
      return;
    }
    parts.push_back({{"robot", robot}, {"grip", "close"}, {"object", name}});
    v.gripped_by[o] = m.robot;
    v.object_at[o].clear();
  }
  std::size_t start = 0;
  json path = json::array();
  for (std::size_t k = 1; k < n; ++k) {
    path.push_back(Joints(m.waypoints[k]));
    const bool last = k + 1 == n;
    if (!last && held(k - 1) == held(k)) continue;
    json part = {{"robot", robot}, {"from", Joints(m.waypoints[start])}, {"path", path}};
    const NamedPlace* to = &end;
    NamedPlace grasp_at;
    if (!last || (drop && held(k - 1))) {
      if (object < 0) {
        v.broken = true;
        return;
      }
      const bool close = !last && held(k);
      part["grip"] = close ? "close" : "open";
      part["object"] = name;
      if (close) {
        grasp_at.name = v.gripped_by[o] >= 0 ? v.robot_at[static_cast<std::size_t>(v.gripped_by[o])]
                                             : v.object_at[o];
        to = &grasp_at;
        v.gripped_by[o] = m.robot;
        v.object_at[o].clear();
      } else {
        if (!last) to = &release;
        v.gripped_by[o] = -1;
        v.object_at[o] = to->name;
      }
    }
    part["move_to"] = to->name;
    if (to->at) part["at"] = Xyz(*to->at);
    v.robot_at[static_cast<std::size_t>(m.robot)] = to->name;
    parts.push_back(std::move(part));
    path = json::array();
    start = k;
  }
}

// Marks the part that lets `object` go as its insertion into `parent`, `offset` (world
// frame) from the parent's position: the simulated driver moves it with the parent from
// then on (drivers/plan_follower.h "assemble_into").
void MarkAssembled(json& parts, const std::string& object, const std::string& parent,
                   const Eigen::Vector3d& offset) {
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (it->value("grip", "") == "open" && it->value("object", "") == object) {
      (*it)["assemble_into"] = parent;
      (*it)["assembled_offset"] = Xyz(offset);
      return;
    }
  }
}

// A bound domain: each step is what the action-semantics core makes of it.
class BoundParts {
 public:
  explicit BoundParts(const World& world) : world_(world) {}

  // Applies one step; returns its parts, or null for a symbolic step (or a broken view).
  // With `motions`, sets it to the step's motions in execution order.
  json Step(DriverView& v, GeometricState& state, const std::string& action,
            const std::vector<std::string>& args, std::vector<Motion>* motions = nullptr) const {
    const ActionBindingSpec* b = world_.scene().FindAction(action);
    if (!b || b->motion == M::kNone || v.broken) return nullptr;
    std::optional<Expected<ActionOutcome, ActionFailure>> outcome;
    try {
      outcome.emplace(ActionMotions(world_, state, *b, args));
    } catch (const InvalidArgument&) {  // a binding naming an argument the step lacks
      v.broken = true;
      return nullptr;
    }
    if (!outcome->has_value()) {
      v.broken = true;
      return nullptr;
    }
    const auto& objects = world_.scene().objects;
    json parts = json::array();
    for (const ActionMotion& am : (*outcome)->motions) {
      const std::size_t o = static_cast<std::size_t>(std::max(am.object, 0));
      // An empty name: where the object lies now.
      const NamedPlace release = am.release.name.empty() && am.object >= 0
                                     ? NamedPlace{v.object_at[o], std::nullopt}
                                     : am.release;
      const NamedPlace end =
          am.end.name.empty() && am.object >= 0 ? NamedPlace{v.object_at[o], std::nullopt} : am.end;
      WriteMotion(parts, v, world_, am.motion, am.object, release, end, am.drop);
      if (v.broken) return nullptr;
      if (am.assemble_into >= 0)
        MarkAssembled(parts, objects[o].name,
                      objects[static_cast<std::size_t>(am.assemble_into)].name,
                      am.assembled_offset);
      if (am.grip_after && am.object >= 0) {
        parts.push_back(
            {{"robot", world_.scene().robots[static_cast<std::size_t>(am.motion.robot)].name},
             {"grip", "close"},
             {"object", objects[o].name}});
        v.gripped_by[o] = am.motion.robot;
        v.object_at[o].clear();
      }
    }
    if (parts.empty()) {
      v.broken = true;
      return nullptr;
    }
    if (motions) {
      motions->clear();
      for (const ActionMotion& am : (*outcome)->motions) motions->push_back(am.motion);
    }
    state = std::move((*outcome)->after);
    return parts;
  }

 private:
  const World& world_;
};

// "pickUp(bottle0, robotleft)", as planner::PlanNode::ActionText.
std::string ActionText(const json& node) {
  std::string text = node.value("action", "") + "(";
  const auto args = node.value("args", std::vector<std::string>{});
  for (std::size_t i = 0; i < args.size(); ++i) text += (i ? ", " : "") + args[i];
  return text + ")";
}

// trajectories[id] of a step's motions (MotionsForPlan's `trajectories`).
void AddTrajectories(json* trajectories, const World& world, const json& node,
                     const std::vector<Motion>& motions) {
  if (!trajectories) return;
  json entries = json::array();
  std::string object;  // the object the step moves, for the held object's runs
  if (const ActionBindingSpec* b = world.scene().FindAction(node.value("action", ""));
      b && b->object_arg >= 0) {
    const std::vector<std::string> args = node.value("args", std::vector<std::string>{});
    if (b->object_arg < static_cast<int>(args.size()))
      object = args[static_cast<std::size_t>(b->object_arg)];
  }
  for (StepTrajectory& s : StepTrajectoriesOf(world, 0, ActionText(node), motions)) {
    s.object = object;
    entries.push_back(StepTrajectoryToJson(s));
  }
  (*trajectories)[node["id"].get<std::string>()] = std::move(entries);
}

void Walk(const World& world, const BoundParts& replay, const json& node, DriverView v,
          GeometricState state, json& out, json* trajectories, int depth) {
  if (depth > 10000) return;
  const std::string kind = node.value("kind", "");
  if (kind == "goal" || !node.contains("id")) return;
  const std::string id = node["id"];
  if (kind == "action" || kind == "sense") {
    std::vector<Motion> motions;
    json parts = replay.Step(v, state, node.value("action", ""),
                             node.value("args", std::vector<std::string>{}),
                             trajectories ? &motions : nullptr);
    if (!parts.is_null()) {
      out[id] = std::move(parts);
      AddTrajectories(trajectories, world, node, motions);
    }
  }
  if (kind == "action" && node.contains("next")) {
    Walk(world, replay, node["next"], std::move(v), std::move(state), out, trajectories, depth + 1);
  } else if (kind == "sense" && node.contains("branches")) {
    for (const auto& [outcome, child] : node["branches"].items())
      Walk(world, replay, child, v, state, out, trajectories, depth + 1);
  }
}

// ---- the stateful (state-map) domains: parts from the recorded transitions --------------

class StateParts {
 public:
  StateParts(const World& world, const StateMap& states,
             const std::vector<planner::NodeTrace>& trace)
      : world_(world), states_(states), trace_(trace) {}

  // The parts of plan node `index` (the transition its state symbol takes), or null.
  json Step(DriverView& v, std::size_t index, std::vector<Motion>* motions = nullptr) const {
    if (v.broken || index >= trace_.size() || !trace_[index].visited ||
        trace_[index].before.empty() || trace_[index].after.empty())
      return nullptr;
    return Transition(v, trace_[index].before.front(), trace_[index].after.front(), motions);
  }

  // The parts of the transition from symbol `from` to `to`, or null (no change, or broken);
  // with `motions`, sets it to the transition's motions.
  json Transition(DriverView& v, const std::string& from, const std::string& to,
                  std::vector<Motion>* motions = nullptr) const {
    if (v.broken || from == to) return nullptr;
    const auto transition = states_.FindTransition(from, to);
    if (!transition || !states_.Contains(to)) {
      v.broken = true;
      return nullptr;
    }
    const GeometricState after = states_.state(to);
    const auto& objects = world_.scene().objects;
    json parts = json::array();
    if (motions) motions->clear();
    for (std::size_t i = 0; i < transition->steps.size(); ++i) {
      const StateStep& step = transition->steps[i];
      const Motion& m = step.motion;
      if (motions) motions->push_back(m);
      const int held = step.during.HeldBy(m.robot);
      const int object = held >= 0 ? held : step.target;
      const std::string name = object >= 0 ? objects[static_cast<std::size_t>(object)].name : "";
      const std::string robot = world_.scene().robots[static_cast<std::size_t>(m.robot)].name;
      const Eigen::VectorXd& q_end = m.waypoints.back();
      const NamedPlace end = (q_end - world_.home(m.robot)).norm() < 1e-9
                                 ? NamedPlace{robot + "@home", std::nullopt}
                                 : NamedPlace{robot + "@" + to + "." + std::to_string(i),
                                              world_.ToolPose(m.robot, q_end).translation()};
      const NamedPlace release =
          object >= 0 ? NamedPlace{name + "@" + to,
                                   after.X_WO[static_cast<std::size_t>(object)].translation()}
                      : NamedPlace{};
      WriteMotion(parts, v, world_, m, object, release, end, false);
      if (v.broken || parts.empty()) {
        v.broken = true;
        return nullptr;
      }
      const GeometricState& next =
          i + 1 < transition->steps.size() ? transition->steps[i + 1].during : after;
      if (object >= 0) {
        const auto o = static_cast<std::size_t>(object);
        const int parent = next.parent[o];
        if (parent >= 0 && step.during.parent[o] != parent) {
          const auto p = static_cast<std::size_t>(parent);
          MarkAssembled(parts, name, objects[p].name,
                        next.X_WO[o].translation() - next.X_WO[p].translation());
        }
      }
      // A grip between motions (a handover: the taker grips after its approach, the giver
      // has let go when it retreats).
      if (step.target >= 0 && next.held[static_cast<std::size_t>(step.target)] &&
          next.held[static_cast<std::size_t>(step.target)]->robot == m.robot) {
        const std::size_t t = static_cast<std::size_t>(step.target);
        if (v.gripped_by[t] != m.robot) {
          json& last = parts.back();
          last["move_to"] = v.gripped_by[t] >= 0
                                ? v.robot_at[static_cast<std::size_t>(v.gripped_by[t])]
                                : v.object_at[t];
          last.erase("at");
          last["grip"] = "close";
          last["object"] = objects[t].name;
          v.robot_at[static_cast<std::size_t>(m.robot)] = last["move_to"];
          v.gripped_by[t] = m.robot;
          v.object_at[t].clear();
        }
      }
    }
    return parts;
  }

 private:
  const World& world_;
  const StateMap& states_;
  const std::vector<planner::NodeTrace>& trace_;
};

// Node ids of the protocol plan tree: "n<index>" or "n<index>_<visit>".
std::optional<std::size_t> NodeIndex(const std::string& id) {
  if (id.size() < 2 || id[0] != 'n') return std::nullopt;
  std::size_t index = 0, i = 1;
  for (; i < id.size() && std::isdigit(static_cast<unsigned char>(id[i])); ++i)
    index = index * 10 + static_cast<std::size_t>(id[i] - '0');
  if (i == 1 || (i < id.size() && id[i] != '_')) return std::nullopt;
  return index;
}

void WalkStates(const World& world, const StateParts& replay, const json& node, DriverView v,
                json& out, json* trajectories, int depth) {
  if (depth > 10000) return;
  const std::string kind = node.value("kind", "");
  if (kind == "goal" || !node.contains("id")) return;
  const std::string id = node["id"];
  if ((kind == "action" || kind == "sense") && node.value("action", "") != "observe") {
    if (const auto index = NodeIndex(id)) {
      std::vector<Motion> motions;
      json parts = replay.Step(v, *index, trajectories ? &motions : nullptr);
      if (!parts.is_null()) {
        out[id] = std::move(parts);
        AddTrajectories(trajectories, world, node, motions);
      }
    }
  }
  if (kind == "action" && node.contains("next")) {
    WalkStates(world, replay, node["next"], std::move(v), out, trajectories, depth + 1);
  } else if (kind == "sense" && node.contains("branches")) {
    for (const auto& [outcome, child] : node["branches"].items())
      WalkStates(world, replay, child, v, out, trajectories, depth + 1);
  }
}

}  // namespace

json MotionsForPlan(const World& world, const json& tree, std::span<const ExecutedAction> prefix,
                    json* trajectories) {
  const BoundParts replay(world);
  DriverView v(world);
  GeometricState state = InitialState(world);
  for (const auto& step : prefix) replay.Step(v, state, step.action, step.args);
  json out = json::object();
  if (trajectories) *trajectories = json::object();
  Walk(world, replay, tree, std::move(v), std::move(state), out, trajectories, 0);
  return out;
}

json StateMotionsForPlan(const World& world, const StateMap& states, const json& tree,
                         const std::vector<planner::NodeTrace>& trace,
                         std::span<const std::string> prefix_states, json* trajectories) {
  const StateParts replay(world, states, trace);
  DriverView v(world);
  for (std::size_t i = 1; i < prefix_states.size(); ++i)
    replay.Transition(v, prefix_states[i - 1], prefix_states[i]);
  json out = json::object();
  if (trajectories) *trajectories = json::object();
  WalkStates(world, replay, tree, std::move(v), out, trajectories, 0);
  return out;
}

void AttachTrajectories(json& tree, const json& trajectories) {
  if (!trajectories.is_object() || trajectories.empty()) return;
  std::vector<json*> stack = {&tree};
  while (!stack.empty()) {
    json& node = *stack.back();
    stack.pop_back();
    if (!node.is_object()) continue;
    if (const std::string id = node.value("id", ""); !id.empty() && trajectories.contains(id))
      node["trajectories"] = trajectories[id];
    if (node.contains("next")) stack.push_back(&node["next"]);
    if (node.contains("branches") && node["branches"].is_object())
      for (auto& [outcome, child] : node["branches"].items()) stack.push_back(&child);
  }
}

std::vector<std::string> MissingMotions(const World& world, const json& tree, const json& motions,
                                        const std::vector<planner::NodeTrace>* trace) {
  std::vector<std::string> missing;
  std::vector<const json*> stack = {&tree};
  while (!stack.empty()) {
    const json& node = *stack.back();
    stack.pop_back();
    if (!node.is_object()) continue;
    const std::string kind = node.value("kind", "");
    const std::string id = node.value("id", "");
    if ((kind == "action" || kind == "sense") && !id.empty() && !motions.contains(id)) {
      const std::string action = node.value("action", "");
      bool moves = false;
      if (trace) {
        const auto index = NodeIndex(id);
        moves = index && *index < trace->size() && (*trace)[*index].visited &&
                !(*trace)[*index].before.empty() && !(*trace)[*index].after.empty() &&
                (*trace)[*index].before.front() != (*trace)[*index].after.front();
      } else {
        const ActionBindingSpec* b = world.scene().FindAction(action);
        moves = b && b->motion != M::kNone;
      }
      if (moves) {
        std::string text = id + " " + action + "(";
        const auto args = node.value("args", std::vector<std::string>{});
        for (std::size_t i = 0; i < args.size(); ++i) text += (i ? ", " : "") + args[i];
        missing.push_back(text + ")");
      }
    }
    if (node.contains("next")) stack.push_back(&node["next"]);
    if (node.contains("branches") && node["branches"].is_object())
      for (const auto& [outcome, child] : node["branches"].items()) stack.push_back(&child);
  }
  return missing;
}

}  // namespace kaboum::tamp
