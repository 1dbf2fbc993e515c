#pragma once
/// @file
/// Generated instances of the TAMP scenarios (REMOVE n, STACKED n; a BIMANUAL ASSEMBLY
/// handover problem) for tests and the
/// paper-table benchmark: the committed scenario's scene.json with its objects (and, for
/// STACKED, its slots) replaced, and a matching problem text. Data only; the scenarios
/// still run through the generic externs. Header-only (nlohmann-json).

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/testing/data.h"

namespace kaboum::testing {

/// A generated scene text and problem text for a scenario folder.
struct TampInstance {
  std::string scene_text;
  std::string problem_text;
};

/// The committed scenario folder `scenarios/<name>`.
inline std::filesystem::path ScenarioDir(const std::string& name) {
  return SourceDir() / "scenarios" / name;
}

/// scenarios/<name>/scene.json parsed.
inline nlohmann::json ScenarioSceneJson(const std::string& name) {
  std::ifstream in(ScenarioDir(name) / "scene.json");
  return nlohmann::json::parse(in);
}

/// The remove_n scene with cans can0.. at `xy` (on the table; `face_base`: each can's x
/// axis points away from the base, so the side grasp approaches radially; else along
/// world x) and the matching problem.
inline TampInstance RemoveCans(nlohmann::json scene,
                               const std::vector<std::pair<double, double>>& xy, bool face_base) {
  scene["objects"] = nlohmann::json::array();
  std::ostringstream objects, init;
  for (std::size_t i = 0; i < xy.size(); ++i) {
    const std::string name = "can" + std::to_string(i);
    const auto [x, y] = xy[i];
    scene["objects"].push_back(
        {{"name", name},
         {"type", "can"},
         {"pose", {{"xyz", {x, y, 0.07}}, {"rpy", {0, 0, face_base ? std::atan2(y, x) : 0.0}}}}});
    objects << (i ? ", " : "") << name;
    init << (i ? ", " : "") << "add(Kf, !isRemoved(" << name << "))";
  }
  TampInstance out;
  out.scene_text = scene.dump();
  out.problem_text = "problem removeGenerated for removeN\n  objects: " + objects.str() +
                     " : object\n  init: " + init.str() +
                     "\n  goal: forallK(?o : object) K(isRemoved(?o))\nend\n";
  return out;
}

/// REMOVE n: n cans facing the arm (their x axis points away from the base, so the side
/// grasp approaches radially), all at 0.52–0.84 m from the base (inside the reach of the
/// generated arm and the UR5, 0.5–0.85 m) and on the table. `line` false: seeded random
/// positions (radius, bearing in ±0.7 rad) at least 0.1 m apart; true: radial rows of up to
/// 4 cans 0.1 m apart, where only a row's front can is free.
inline TampInstance RemoveInstance(int n, bool line) {
  nlohmann::json scene = ScenarioSceneJson("remove_n");
  std::vector<std::pair<double, double>> xy;
  if (line) {
    const int rows = (n + 3) / 4;
    for (int i = 0; i < n; ++i) {
      const int row = i % rows;
      const int k = i / rows;
      const double angle = rows == 1 ? 0.0 : -0.6 + 1.2 * row / (rows - 1);
      const double r = 0.52 + 0.1 * k;
      xy.emplace_back(r * std::cos(angle), r * std::sin(angle));
    }
  } else {
    std::mt19937 rng(42 + n);
    std::uniform_real_distribution<double> ur(0.52, 0.84), ua(-0.7, 0.7);
    while (static_cast<int>(xy.size()) < n) {
      const double r = ur(rng);
      const double a = ua(rng);
      const std::pair<double, double> p(r * std::cos(a), r * std::sin(a));
      bool clear = true;
      for (const auto& q : xy)
        clear = clear && std::hypot(p.first - q.first, p.second - q.second) > 0.1;
      if (clear) xy.push_back(p);
    }
  }
  return RemoveCans(std::move(scene), xy, /*face_base=*/true);
}

/// REMOVE with a shelf (the variant that needs sampling transit): the remove_n scene with
/// the project's generated arm only (no "prefer"), two shelf posts standing on the table
/// between the arm's home pose (tool at (0.66, 0, 0.51) m) and the cans on either side,
/// and five cans: can0 in front (0.65, 0), can1 / can2 at (0.55, ±0.3), can3 / can4
/// behind them at (0.72, ±0.3), grasped along world x. The direct joint interpolation
/// from home to above the pre-grasp of can1..can4 (and back from the lift) sweeps through
/// a post; `sampling` true sets sampling.transit "sampling" (OMPL paths around the posts),
/// false keeps "direct" (then only can0 can be picked).
inline TampInstance RemoveShelfInstance(bool sampling) {
  nlohmann::json scene = ScenarioSceneJson("remove_n");
  scene["description"] =
      "REMOVE with a shelf: two posts between the arm's home and the cans; transit needs sampling";
  for (auto& robot : scene["robots"]) robot.erase("prefer");
  scene["sampling"]["transit"] = sampling ? "sampling" : "direct";
  for (const double y : {0.15, -0.15})
    scene["static"].push_back({{"name", y > 0 ? "post_left" : "post_right"},
                               {"shape", {{"box", {0.04, 0.04, 0.7}}}},
                               {"pose", {{"xyz", {0.6, y, 0.35}}}}});
  return RemoveCans(std::move(scene),
                    {{0.65, 0.0}, {0.55, 0.3}, {0.55, -0.3}, {0.72, 0.3}, {0.72, -0.3}},
                    /*face_base=*/false);
}

/// STACKED n: three stacks (left, centre, right) of n slots each, 5 cm apart on the table,
/// b1..b(n-1) on the left, g in the centre; the goal is the stack g, b1, .., b(n-1) on the
/// right. Stacks taller than 6 use a 0.1 m transit lift so the top slots stay in reach.
inline TampInstance StackedInstance(int n) {
  nlohmann::json scene = ScenarioSceneJson("stacked_n");
  if (n > 6) scene["sampling"]["lift_height"] = 0.1;
  const double x = scene["locations"][0]["pose"]["xyz"][0];
  const std::vector<std::pair<std::string, double>> stacks = {
      {"left", 0.45}, {"centre", 0.0}, {"right", -0.45}};
  scene["locations"] = nlohmann::json::array();
  std::ostringstream slots, init, goal, blocks;
  init << "add(Kf, handEmpty(mobile))";
  for (const auto& [name, y] : stacks) {
    for (int k = 1; k <= n; ++k) {
      std::ostringstream sn;
      sn << name << k;
      const std::string slot = sn.str();
      scene["locations"].push_back(
          {{"name", slot}, {"pose", {{"xyz", {x, y, 0.3 + 0.025 + 0.05 * (k - 1)}}}}});
      slots << (slots.tellp() > 0 ? ", " : "") << slot;
      if (k == 1) {
        init << ", add(Kf, ground(" << slot << "))";
      } else {
        init << ", add(Kf, above(" << slot << ", " << name << (k - 1) << "))";
      }
      const bool occupied = (name == "left" && k < n) || (name == "centre" && k == 1);
      init << ", add(Kf, " << (occupied ? "!" : "") << "free(" << slot << "))";
    }
  }
  scene["objects"] = nlohmann::json::array();
  for (int k = 1; k < n; ++k) {
    std::ostringstream bn, ln;
    bn << 'b' << k;
    ln << "left" << k;
    const std::string b = bn.str();
    scene["objects"].push_back({{"name", b}, {"type", "block"}, {"location", ln.str()}});
    blocks << b << ", ";
    init << ", add(Kf, getObjectLocation(" << b << ") = left" << k << ")";
    goal << " & K(right" << (k + 1) << " = getObjectLocation(" << b << "))";
  }
  scene["objects"].push_back({{"name", "g"}, {"type", "block"}, {"location", "centre1"}});
  init << ", add(Kf, getObjectLocation(g) = centre1)";
  std::ostringstream problem;
  problem << "problem stackedGenerated for stacked\n  objects: " << blocks.str()
          << "g : block\n  mobile : robot\n  " << slots.str() << " : slot\n  init: " << init.str()
          << "\n  goal: K(right1 = getObjectLocation(g))" << goal.str() << "\nend\n";
  TampInstance out;
  out.scene_text = scene.dump();
  out.problem_text = problem.str();
  return out;
}

/// A BIMANUAL ASSEMBLY problem (scenarios/bimanual_assembly domain) whose goal only a
/// handover reaches: robot2 holding bearing o2, which only robot1 can pick.
inline std::string BimanualHandoverProblem() {
  return R"(problem handover for bimanualAssembly
  objects: o1, o2, o3, o4 : object
           robot1, robot2 : robot
  init: add(Kf, isHandEmpty(robot1)), add(Kf, isHandEmpty(robot2)),
        add(Kf, isAPipe(o1)), add(Kf, isABearing(o2)), add(Kf, isABearing(o3)), add(Kf, isATree(o4)),
        add(Kf, !isGrasped(o1)), add(Kf, !isGrasped(o2)), add(Kf, !isGrasped(o3)), add(Kf, !isGrasped(o4)),
        add(Kf, !isContained(o1)), add(Kf, !isContained(o2)), add(Kf, !isContained(o3)),
        add(Kf, !isContained(o4))
  goal: K(isRobotGrasps(robot2, o2))
end
)";
}

}  // namespace kaboum::testing
