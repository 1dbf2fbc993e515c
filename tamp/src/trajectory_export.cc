#include "kaboum/tamp/trajectory_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/scene_view.h"

namespace kaboum::tamp {

std::vector<double> MaxVelocities(const World& world, int r) {
  const Eigen::VectorXd& v = world.robot(r).velocity_limits();
  std::vector<double> out(static_cast<std::size_t>(v.size()));
  for (Eigen::Index d = 0; d < v.size(); ++d)
    out[static_cast<std::size_t>(d)] = std::isfinite(v[d]) && v[d] > 0 ? v[d] : kDefaultMaxVelocity;
  return out;
}

std::vector<double> WaypointTimes(const World& world, const Motion& m) {
  std::vector<double> times;
  if (m.waypoints.empty()) return times;
  const std::vector<double> v = MaxVelocities(world, m.robot);
  times.push_back(0.0);
  for (std::size_t i = 1; i < m.waypoints.size(); ++i) {
    double T = 0.0;
    for (Eigen::Index j = 0; j < m.waypoints[i].size(); ++j) {
      const double delta = std::abs(m.waypoints[i][j] - m.waypoints[i - 1][j]);
      T = std::max({T, 1.875 * delta / v[static_cast<std::size_t>(j)],
                    std::sqrt(5.7735 * delta / kDefaultMaxAcceleration)});
    }
    times.push_back(times.back() + T);
  }
  return times;
}

std::vector<StepTrajectory> StepTrajectoriesOf(const World& world, std::size_t node,
                                               const std::string& action,
                                               const std::vector<Motion>& motions) {
  std::vector<StepTrajectory> out;
  std::map<int, std::size_t> entry;  // robot -> index in out
  double t0 = 0.0;
  for (const Motion& m : motions) {
    if (m.empty() || m.robot < 0) continue;
    auto it = entry.find(m.robot);
    if (it == entry.end()) {
      StepTrajectory s;
      s.node = node;
      s.action = action;
      s.robot = world.scene().robots[static_cast<std::size_t>(m.robot)].name;
      const auto& model = world.robot(m.robot);
      for (int d = 0; d < model.num_dofs(); ++d)
        s.joints.push_back(model.joints()[static_cast<std::size_t>(model.joint_of_dof(d))].name);
      out.push_back(std::move(s));
      it = entry.emplace(m.robot, out.size() - 1).first;
    }
    StepTrajectory& s = out[it->second];
    const std::vector<double> t = WaypointTimes(world, m);
    for (std::size_t i = 0; i < m.waypoints.size(); ++i) {
      s.times.push_back(t0 + t[i]);
      s.positions.push_back(m.waypoints[i]);
      const std::size_t segment = i < m.held.size() ? i : m.held.size() - 1;
      s.held.push_back(m.held.empty() ? std::nullopt : m.held[segment]);
    }
    t0 += t.back();
  }
  return out;
}

std::vector<StepTrajectory> StepTrajectories(const World& world, const planner::PlanTree& plan,
                                             const std::vector<ReplayedAction>& replayed) {
  std::vector<StepTrajectory> out;
  for (const ReplayedAction& a : replayed) {
    const std::string action = a.node < plan.nodes.size() ? plan.nodes[a.node].ActionText() : "";
    for (StepTrajectory& s : StepTrajectoriesOf(world, a.node, action, a.motions))
      out.push_back(std::move(s));
  }
  return out;
}

nlohmann::json StepTrajectoryToJson(const StepTrajectory& s) {
  nlohmann::json positions = nlohmann::json::array();
  for (const auto& q : s.positions)
    positions.push_back(std::vector<double>(q.data(), q.data() + q.size()));
  nlohmann::json out{{"action", s.action},
                     {"robot", s.robot},
                     {"joints", s.joints},
                     {"times", s.times},
                     {"positions", std::move(positions)}};
  // Runs of positions holding the same thing (one grasp keeps one X_TO).
  nlohmann::json held = nlohmann::json::array();
  for (std::size_t i = 0; i < s.held.size();) {
    std::size_t j = i;
    const std::optional<Held>& h = s.held[i];
    while (j + 1 < s.held.size() && s.held[j + 1].has_value() == h.has_value() &&
           (!h || (s.held[j + 1]->object_type == h->object_type &&
                   s.held[j + 1]->X_TO.matrix() == h->X_TO.matrix()))) {
      ++j;
    }
    if (h) {
      held.push_back({{"from", i},
                      {"to", j},
                      {"object", s.object},
                      {"type", h->object_type},
                      {"X_TO", PoseJson(h->X_TO)}});
    }
    i = j + 1;
  }
  if (!held.empty()) out["held"] = std::move(held);
  return out;
}

nlohmann::json StepTrajectoriesToJson(const std::vector<StepTrajectory>& steps) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& s : steps) {
    nlohmann::json j = StepTrajectoryToJson(s);
    j["node"] = s.node;
    out.push_back(std::move(j));
  }
  return out;
}

std::string MotionSummary(const std::vector<StepTrajectory>& steps, std::size_t node) {
  std::string out;
  for (const auto& s : steps) {
    if (s.node != node) continue;
    char b[160];
    std::snprintf(b, sizeof(b), "%s: %zu waypoints, %.2f s", s.robot.c_str(), s.positions.size(),
                  s.duration());
    out += (out.empty() ? "" : "; ") + std::string(b);
  }
  return out;
}

std::string PlanTreeToDotWithMotions(const planner::PlanTree& plan,
                                     const std::vector<StepTrajectory>& steps) {
  const auto escape = [](const std::string& text) {
    std::string out;
    for (char c : text) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out;
  };
  std::ostringstream out;
  out << "digraph plan {\n  node [fontname=\"Helvetica\"];\n";
  std::set<std::size_t> seen;
  std::function<void(std::size_t)> visit = [&](std::size_t i) {
    if (plan.empty() || !seen.insert(i).second) return;
    const planner::PlanNode& n = plan.nodes[i];
    out << "  n" << i;
    switch (n.kind) {
      case planner::PlanNode::Kind::kAction: {
        std::string label = escape(n.ActionText());
        std::string motion = escape(MotionSummary(steps, i));
        for (std::size_t at; (at = motion.find("; ")) != std::string::npos;)
          motion.replace(at, 2, "\\n");
        if (!motion.empty()) label += "\\n" + motion;
        out << " [shape=box, label=\"" << label << "\"];\n  n" << i << " -> n" << n.next << ";\n";
        visit(n.next);
        break;
      }
      case planner::PlanNode::Kind::kBranch:
        out << " [shape=diamond, label=\"" << escape(n.observation) << "?\"];\n";
        for (const auto& e : n.branches)
          out << "  n" << i << " -> n" << e.node << " [label=\"" << escape(e.outcome) << "\"];\n";
        for (const auto& e : n.branches) visit(e.node);
        break;
      case planner::PlanNode::Kind::kGoal:
        out << " [shape=doublecircle, label=\"goal\"];\n";
        break;
    }
  };
  visit(plan.root);
  out << "}\n";
  return out.str();
}

}  // namespace kaboum::tamp
