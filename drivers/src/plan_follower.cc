#include "kaboum/drivers/plan_follower.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "kaboum/common/error.h"
#include "kaboum/protocol/plan_tree.h"

namespace kaboum::drivers {
namespace {

using nlohmann::json;

// How far (rad or m, per joint) a robot may be from a part's "from" (JSON round trips of
// the same doubles are exact; this absorbs a driver's last control step).
constexpr double kStartTolerance = 1e-6;

// Replaces "$k" (1-based argument index) in `text` by the step's k-th argument.
std::string Substitute(const std::string& text, const json& args) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '$' && i + 1 < text.size() &&
        std::isdigit(static_cast<unsigned char>(text[i + 1]))) {
      std::size_t j = i + 1;
      std::size_t k = 0;
      while (j < text.size() && std::isdigit(static_cast<unsigned char>(text[j]))) {
        k = k * 10 + static_cast<std::size_t>(text[j] - '0');
        ++j;
      }
      if (k == 0 || k > args.size()) {
        throw InvalidArgument("action template '" + text + "' refers to argument $" +
                              std::to_string(k) + " but the step has " +
                              std::to_string(args.size()) + " arguments");
      }
      out += args[k - 1].is_string() ? args[k - 1].get<std::string>() : args[k - 1].dump();
      i = j - 1;
    } else {
      out += text[i];
    }
  }
  return out;
}

}  // namespace

PlanFollower::PlanFollower(Driver& driver, const json& actions)
    : driver_(driver), actions_(actions.is_null() ? json::object() : actions) {
  if (!actions_.is_object()) {
    throw InvalidArgument("plan follower: action templates must be a JSON object, got '" +
                          actions.dump() + "'");
  }
}

std::string PlanFollower::RunStep(const json& step, bool sensing, bool* sensed,
                                  const ReportFn& report, const StopFn& should_stop,
                                  bool* stopped) {
  StepReport r;
  r.node_id = step.value("node", "");
  r.label = protocol::StepLabel(step);
  r.state = protocol::StepState::kRunning;
  report(r);
  auto fail = [&](const std::string& message) {
    r.state = protocol::StepState::kFailed;
    r.message = message;
    report(r);
    return message;
  };
  if (auto begin = driver_.BeginStep(r.label); !begin) return fail(begin.error().message);
  const std::string action = step.value("action", "");
  const json args = step.value("args", json::array());
  json templates = actions_.contains(action) ? actions_[action] : json::object();
  if (!templates.is_array()) templates = json::array({templates});
  // The daemon's own parts (a TAMP scene's motion) replace the templates' motion parts.
  const bool daemon_parts = step.contains("parts") && step["parts"].is_array();
  const json parts = daemon_parts ? step["parts"] : templates;
  std::string literal;
  for (const json& t : templates) {
    if (literal.empty() && t.contains("sense") && t["sense"].is_string())
      literal = Substitute(t["sense"], args);
  }
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const json& tmpl = parts[i];
    auto field = [&](const char* key) {
      return tmpl.contains(key) && tmpl[key].is_string() ? Substitute(tmpl[key], args)
                                                         : std::string();
    };
    const std::string robot = field("robot");
    const std::string target = field("move_to");
    const json* path = tmpl.contains("path")               ? &tmpl["path"]
                       : (i == 0 && step.contains("path")) ? &step["path"]
                                                           : nullptr;
    if (!target.empty() || path) {
      if (robot.empty()) return fail("template of '" + action + "' moves but names no robot");
      std::vector<std::vector<double>> waypoints;
      const auto state = driver_.ReadState();
      auto it = state.joints.find(robot);
      if (it == state.joints.end()) return fail("driver has no robot '" + robot + "'");
      if (tmpl.contains("from")) {
        // A certified motion is only valid from where it was checked to start.
        std::vector<double> from;
        try {
          from = tmpl["from"].get<std::vector<double>>();
        } catch (const json::exception& e) {
          return fail("part 'from' of '" + action + "' is not a joint vector: " + e.what());
        }
        double gap =
            from.size() == it->second.size() ? 0.0 : std::numeric_limits<double>::infinity();
        for (std::size_t j = 0; j < from.size() && j < it->second.size(); ++j)
          gap = std::max(gap, std::abs(from[j] - it->second[j]));
        if (!(gap <= kStartTolerance)) {
          return fail("part " + std::to_string(i) + " of '" + action + "' starts " +
                      std::to_string(gap) + " rad/m away from where " + robot + " is (tolerance " +
                      std::to_string(kStartTolerance) +
                      "): the certified motion does not start here");
        }
      }
      if (tmpl.contains("at") && !target.empty()) {
        try {
          driver_.DefineLocation(target, tmpl["at"].get<std::array<double, 3>>());
        } catch (const json::exception& e) {
          return fail("part 'at' of '" + action + "' is not [x, y, z]: " + e.what());
        }
      }
      waypoints.push_back(it->second);
      if (path) {
        try {
          for (const auto& q : *path) waypoints.push_back(q.get<std::vector<double>>());
        } catch (const json::exception& e) {
          return fail("step path of '" + action + "' is not a list of joint vectors: " + e.what());
        }
      } else {
        auto q = driver_.ConfigAt(robot, target);
        if (!q) return fail("no joint configuration of " + robot + " at '" + target + "'");
        waypoints.push_back(*q);
      }
      QuinticTrajectory traj;
      try {
        traj = QuinticTrajectory::Plan(waypoints, driver_.Limits(robot));
      } catch (const Error& e) {
        return fail(e.what());
      }
      const double base = static_cast<double>(i) / static_cast<double>(parts.size());
      auto progress = [&](double p) {
        // Report at most every 10 % to keep status traffic small.
        const double total = base + p / static_cast<double>(parts.size());
        if (total >= 1.0 || total - r.progress >= 0.1) {
          r.progress = total;
          report(r);
        }
      };
      auto res = driver_.ExecuteTrajectory(robot, traj, target, progress, should_stop);
      if (!res) {
        if (should_stop && should_stop()) *stopped = true;
        return fail(res.error().message);
      }
    }
    if (const std::string grip = field("grip"); !grip.empty()) {
      if (grip != "open" && grip != "close") {
        return fail("template of '" + action + "': grip is '" + grip + "', expected open/close");
      }
      auto res = driver_.Gripper(robot, grip == "close", field("object"));
      if (!res) return fail(res.error().message);
    }
    if (const std::string parent = field("assemble_into"); !parent.empty()) {
      if (field("grip") != "open")
        return fail("part of '" + action + "' assembles into " + parent +
                    " but does not open the gripper");
      std::array<double, 3> offset{};
      try {
        offset = tmpl.at("assembled_offset").get<std::array<double, 3>>();
      } catch (const json::exception& e) {
        return fail("part 'assembled_offset' of '" + action + "' is not [x, y, z]: " + e.what());
      }
      auto res = driver_.Assemble(field("object"), parent, offset);
      if (!res) return fail(res.error().message);
    }
  }
  if (sensing) {
    if (literal.empty()) literal = step.value("sensed", "");
    if (literal.empty()) return fail("sensing step '" + r.label + "' names nothing to sense");
    const SenseResult s = driver_.Sense(literal);
    if (!s) return fail(s.error().message);
    *sensed = s->value;
    r.message = literal + " = " + (s->value ? "true" : "false") + " (" + s->message + ")";
  }
  r.state = protocol::StepState::kSucceeded;
  r.progress = 1.0;
  report(r);
  return "";
}

BranchOutcome PlanFollower::RunBranch(const json& branch, const ReportFn& report,
                                      const StopFn& should_stop) {
  if (!branch.is_object() || !branch.contains("steps") || !branch["steps"].is_array()) {
    throw InvalidArgument("plan follower: malformed branch '" + branch.dump().substr(0, 200) + "'");
  }
  BranchOutcome out;
  // A step the daemon marked as moving must bring its motion: without it the world would not
  // change while the step reports success. Such a branch is refused before anything runs.
  std::vector<const json*> all;
  for (const auto& step : branch["steps"]) all.push_back(&step);
  if (branch.contains("sense") && branch["sense"].is_object()) all.push_back(&branch["sense"]);
  for (const json* step : all) {
    if (!step->is_object() || !step->value("moves", false) ||
        (step->contains("parts") && (*step)["parts"].is_array()))
      continue;
    StepReport r;
    r.node_id = step->value("node", "");
    r.label = protocol::StepLabel(*step);
    r.state = protocol::StepState::kFailed;
    r.message = "internal error: step " + r.label + " (action " + step->value("action", "") +
                ") is bound to geometry but carries no motion; the branch is not run";
    report(r);
    out.kind = BranchOutcome::Kind::kRefused;
    out.node_id = r.node_id;
    out.message = r.message;
    return out;
  }
  auto run = [&](const json& step, bool sensing) {
    bool stopped = false;
    bool value = false;
    if (should_stop && should_stop()) {
      out.kind = BranchOutcome::Kind::kStopped;
      out.node_id = step.value("node", "");
      out.message = "stopped before " + protocol::StepLabel(step);
      return false;
    }
    const std::string err = RunStep(step, sensing, &value, report, should_stop, &stopped);
    out.node_id = step.value("node", "");
    if (!err.empty()) {
      out.kind = stopped ? BranchOutcome::Kind::kStopped : BranchOutcome::Kind::kFailed;
      out.message = err;
      return false;
    }
    out.sensed = value;
    return true;
  };
  for (const auto& step : branch["steps"]) {
    if (!run(step, false)) return out;
  }
  if (branch.contains("sense") && !branch["sense"].is_null()) {
    if (!run(branch["sense"], true)) return out;
    out.kind = BranchOutcome::Kind::kSensed;
    return out;
  }
  out.kind = BranchOutcome::Kind::kGoal;
  out.node_id.clear();
  return out;
}

}  // namespace kaboum::drivers
