// `kaboum robot check URDF ...`: what the loader made of a robot and the bounded-vs-exact
// property test on it (geometry::RunRobotCheck), as a readable report or --json.
// Exit codes: 0 both guarantees hold, 1 a false negative or a false alarm beyond ε, 2 bad
// input (file, URDF, option).

#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "exit_guard.h"
#include "kaboum/client/cli.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/robot_check.h"

namespace kaboum::client {
namespace {

using namespace kaboum::geometry;

struct RobotCommandOptions {
  std::string urdf;
  RobotCheckOptions check;
  std::string cache_dir;
  bool no_cache = false;
  bool json = false;
};

// Whether a measured distance is over a link's bound by more than floating-point noise
// (distances of points on the bound's own surface come out at about 1e-18 m, not 0).
bool Exceeds(double distance, double bound) { return distance > bound + 1e-12 + 1e-9 * bound; }

std::string Num(double v, const char* format = "%.6g") {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

// JSON has no infinity: unlimited values are null.
nlohmann::json JsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

nlohmann::json JsonVector(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

double PerCheckMicroseconds(double seconds, int checks) {
  return checks > 0 ? 1e6 * seconds / checks : 0.0;
}

nlohmann::json PropertyJson(const RobotCheckProperty& p, double epsilon) {
  return {{"checks", p.checks},
          {"exact_collisions", p.exact_collisions},
          {"bounded_collisions", p.bounded_collisions},
          {"false_negatives", p.false_negatives},
          {"false_alarms", p.false_alarms},
          {"worst_false_alarm_distance", p.worst_false_alarm},
          {"worst_false_alarm_over_epsilon", p.worst_false_alarm / epsilon},
          {"worst_check", p.worst_check},
          {"bounded_us_per_check", PerCheckMicroseconds(p.bounded_seconds, p.checks)},
          {"exact_us_per_check", PerCheckMicroseconds(p.exact_seconds, p.checks)},
          {"mean_swept_pieces", p.bounded_pieces},
          {"mean_dense_steps", p.dense_steps}};
}

nlohmann::json ReportJson(const RobotCheckReport& r) {
  nlohmann::json j = {{"command", "robot check"},
                      {"urdf", r.urdf.string()},
                      {"robot", r.robot},
                      {"epsilon", r.epsilon},
                      {"margin", r.margin},
                      {"link_epsilon", r.link_epsilon},
                      {"dofs", r.dofs},
                      {"base_link", r.base_link},
                      {"tool_link", r.tool_link},
                      {"load_seconds", r.load_seconds},
                      {"home", JsonVector(r.home)},
                      {"reach", {{"min", r.reach_min}, {"max", r.reach_max}}},
                      {"dense_step", r.dense_step},
                      {"passed", r.passed()}};
  for (const RobotCheckJoint& jt : r.joints) {
    nlohmann::json row = {{"name", jt.name},
                          {"type", jt.type},
                          {"parent", jt.parent},
                          {"child", jt.child},
                          {"axis", {jt.axis.x(), jt.axis.y(), jt.axis.z()}},
                          {"lower", JsonNumber(jt.lower)},
                          {"upper", JsonNumber(jt.upper)},
                          {"max_velocity", JsonNumber(jt.max_velocity)},
                          {"dof", jt.dof}};
    if (!jt.mimic.empty())
      row["mimic"] = {
          {"joint", jt.mimic}, {"multiplier", jt.mimic_multiplier}, {"offset", jt.mimic_offset}};
    j["joints"].push_back(row);
  }
  for (const RobotCheckLink& l : r.links) {
    nlohmann::json row = {{"name", l.name},
                          {"triangles", l.triangles},
                          {"pieces", l.pieces},
                          {"vertices", l.vertices},
                          {"bound", JsonNumber(l.bound)},
                          {"bound_kind", "decomposition target"},
                          {"certified_hausdorff", JsonNumber(l.certified_hausdorff)},
                          {"sampled_hausdorff", l.sampled_hausdorff},
                          {"vertices_outside", l.vertices_outside},
                          {"decomposition_seconds", l.seconds},
                          {"cache_hits", l.cache_hits},
                          {"decomposed", l.decomposed},
                          {"elements", nlohmann::json::array()}};
    for (const UrdfElementStats& e : l.elements)
      row["elements"].push_back({{"kind", e.kind},
                                 {"file", e.file.string()},
                                 {"triangles", e.triangles},
                                 {"pieces", e.pieces},
                                 {"vertices", e.vertices},
                                 {"bound", JsonNumber(e.bound)},
                                 {"certified_hausdorff", JsonNumber(e.certified_hausdorff)},
                                 {"cache_hit", e.cache_hit},
                                 {"seconds", e.seconds}});
    j["links"].push_back(row);
  }
  for (const RobotCheckFrame& f : r.frames) {
    const Eigen::Vector3d p = f.X_BF.translation();
    j["frames"].push_back(
        {{"name", f.name}, {"tool", f.tool}, {"xyz_at_home", {p.x(), p.y(), p.z()}}});
  }
  j["self_collision_at_home"] = nlohmann::json::array();
  for (const RobotCheckSelfPair& p : r.self_pairs)
    if (p.bounded || p.exact)
      j["self_collision_at_home"].push_back({{"a", p.a},
                                             {"b", p.b},
                                             {"bounded", p.bounded},
                                             {"exact", p.exact},
                                             {"exact_distance", p.exact_distance}});
  j["self_pairs_tested"] = r.self_pairs.size();
  j["self_false_negatives"] = r.self_false_negatives();
  j["configurations"] = PropertyJson(r.configurations, r.epsilon);
  j["motions"] = PropertyJson(r.motions, r.epsilon);
  return j;
}

void PrintProperty(const char* title, const RobotCheckProperty& p, double epsilon) {
  std::cout << title << ": " << p.checks << " checks, " << p.exact_collisions
            << " exact collisions, " << p.bounded_collisions << " bounded\n"
            << "  false negatives " << p.false_negatives << (p.false_negatives ? "  FAIL" : "  ok")
            << "\n  false alarms " << p.false_alarms;
  if (p.false_alarms > 0)
    std::cout << ", worst exact distance " << Num(p.worst_false_alarm)
              << " m = " << Num(p.worst_false_alarm / epsilon, "%.3f") << " eps (check "
              << p.worst_check << ")" << (p.worst_false_alarm <= epsilon ? "  ok" : "  FAIL");
  std::cout << "\n  CPU time per check: bounded "
            << Num(PerCheckMicroseconds(p.bounded_seconds, p.checks), "%.1f") << " us, exact "
            << Num(PerCheckMicroseconds(p.exact_seconds, p.checks), "%.1f") << " us";
  if (p.dense_steps > 0)
    std::cout << " (mean " << Num(p.bounded_pieces, "%.0f") << " swept pieces; "
              << Num(p.dense_steps, "%.0f") << " exact sub-steps)";
  std::cout << "\n";
}

void PrintReport(const RobotCheckReport& r) {
  std::cout << "robot " << r.robot << " (" << r.urdf.string() << "): " << r.dofs << " dofs, "
            << r.joints.size() << " joints, " << r.links.size() << " links, loaded in "
            << Num(r.load_seconds, "%.2f") << " s\n"
            << "eps " << Num(r.epsilon) << " m, GJK margin " << Num(r.margin) << " m, link models: "
            << (r.link_epsilon > 0 ? "decomposed within " + Num(r.link_epsilon) + " m"
                                   : std::string("one hull per mesh"))
            << "\n\njoints\n";
  for (const RobotCheckJoint& j : r.joints) {
    std::cout << "  " << j.name << "  " << j.type << "  " << j.parent << " -> " << j.child;
    if (j.type != "fixed")
      std::cout << "  axis (" << Num(j.axis.x()) << " " << Num(j.axis.y()) << " " << Num(j.axis.z())
                << ")  limits [" << Num(j.lower) << ", " << Num(j.upper) << "]  vmax "
                << Num(j.max_velocity);
    if (!j.mimic.empty())
      std::cout << "  mimics " << j.mimic << " x" << Num(j.mimic_multiplier) << " + "
                << Num(j.mimic_offset);
    std::cout << "\n";
  }
  std::cout << "\nlinks (bound = the decomposition target eps_d; certified = certified upper bound "
               "of the one-sided Hausdorff distance from the link model to the mesh; sampled = "
               "the same distance measured by surface sampling)\n";
  for (const RobotCheckLink& l : r.links) {
    std::cout << "  " << l.name;
    if (l.triangles == 0) {
      std::cout << "  (no geometry)\n";
      continue;
    }
    std::cout << "  " << l.triangles << " triangles -> " << l.pieces << " pieces, " << l.vertices
              << " vertices, bound " << Num(l.bound) << " m, certified ";
    if (std::isnan(l.certified_hausdorff)) {
      std::cout << "-";
    } else {
      std::cout << Num(l.certified_hausdorff) << " m ("
                << Num(r.link_epsilon > 0 ? l.certified_hausdorff / r.link_epsilon : 0, "%.2f")
                << " eps_d)";
      if (Exceeds(l.certified_hausdorff, l.bound)) std::cout << " NOT WITHIN ITS BOUND";
    }
    std::cout << ", sampled " << Num(l.sampled_hausdorff) << " m";
    if (Exceeds(l.sampled_hausdorff, l.bound)) std::cout << " OVER ITS BOUND";
    if (l.vertices_outside > 0) std::cout << ", " << l.vertices_outside << " vertices OUTSIDE";
    std::cout << ", "
              << (l.decomposed   ? "decomposed in " + Num(l.seconds, "%.2f") + " s"
                  : l.cache_hits ? std::string("cache hit")
                                 : std::string("no decomposition"))
              << "\n";
    for (const UrdfElementStats& e : l.elements)
      std::cout << "      " << e.kind << (e.file.empty() ? "" : " " + e.file.string()) << "\n";
  }
  std::cout << "\nframes (leaf links; base " << r.base_link << ")\n";
  for (const RobotCheckFrame& f : r.frames) {
    const Eigen::Vector3d p = f.X_BF.translation();
    std::cout << "  " << f.name << (f.tool ? "  [tool]" : "") << "  at home (" << Num(p.x(), "%.4f")
              << " " << Num(p.y(), "%.4f") << " " << Num(p.z(), "%.4f") << ")\n";
  }
  std::cout << "\nreach of " << r.tool_link << " from " << r.base_link << ": "
            << Num(r.reach_min, "%.4f") << " .. " << Num(r.reach_max, "%.4f") << " m over "
            << r.configurations.checks + 1 << " configurations\n";
  std::cout << "self-collision at home (q = 0 within limits), " << r.self_pairs.size()
            << " pairs tested:";
  int shown = 0;
  for (const RobotCheckSelfPair& p : r.self_pairs) {
    if (!p.bounded && !p.exact) continue;
    ++shown;
    std::cout << "\n  " << p.a << " / " << p.b << ": bounded " << (p.bounded ? "collides" : "free")
              << ", exact " << (p.exact ? "collides" : "free (" + Num(p.exact_distance) + " m)")
              << (p.exact && !p.bounded ? "  FAIL" : "");
  }
  std::cout << (shown ? "\n" : " none\n") << "\n";
  PrintProperty("configurations vs random boxes", r.configurations, r.epsilon);
  PrintProperty("motions vs random boxes", r.motions, r.epsilon);
  std::cout << "\n"
            << (r.passed() ? "PASSED" : "FAILED")
            << ": false negatives must be 0 and every false alarm within eps\n";
}

int RunRobotCheckCommand(RobotCommandOptions o) {
  if (!o.cache_dir.empty()) o.check.cache_directory = o.cache_dir;
  o.check.use_cache = !o.no_cache;
  const RobotCheckReport report = RunRobotCheck(o.urdf, o.check);
  if (o.json)
    std::cout << ReportJson(report).dump(2) << "\n";
  else
    PrintReport(report);
  return report.passed() ? 0 : 1;
}

}  // namespace

void AddRobotCommands(CLI::App& app, int* exit_code) {
  auto* robot = app.add_subcommand("robot", "Robot models from URDF");
  robot->require_subcommand(1);
  auto o = std::make_shared<RobotCommandOptions>();
  auto* check = robot->add_subcommand(
      "check",
      "Joints, links, link models, reach, self-collision and the bounded-vs-exact property test");
  check->add_option("urdf", o->urdf, "URDF file")->required();
  check->add_option("-e,--epsilon", o->check.epsilon, "Predicate precision eps (m, > 0)")
      ->capture_default_str();
  check
      ->add_option("--margin", o->check.margin,
                   "GJK margin (eps-enlargement, m; links within eps/2 - margin)")
      ->capture_default_str();
  check->add_option(
      "--link-epsilon", o->check.link_epsilon,
      "Links' decomposition eps_d (m; default eps/2 - margin; 0 = one hull per mesh)");
  check->add_option("--samples", o->check.samples, "Random configurations vs boxes (N)")
      ->capture_default_str();
  check->add_option("--sweeps", o->check.sweeps, "Random joint-space motions vs boxes (M)")
      ->capture_default_str();
  check->add_option("--seed", o->check.seed, "Seed of every random draw")->capture_default_str();
  check->add_option("--tool", o->check.tool_link, "Tool link (default: the deepest leaf link)");
  check
      ->add_option("--max-joint-step", o->check.max_joint_step,
                   "Largest joint step of a motion (rad; fraction of travel for prismatic)")
      ->capture_default_str();
  check
      ->add_option("--dense-step", o->check.dense_step,
                   "Largest point motion between exact sub-steps (m; 0 = eps/20)")
      ->capture_default_str();
  check
      ->add_option("--hausdorff-samples", o->check.hausdorff_samples,
                   "Surface samples per link for the measured Hausdorff distance (0 = skip)")
      ->capture_default_str();
  check->add_option("--cache-dir", o->cache_dir,
                    "Decomposition cache folder (default $KABOUM_CACHE_DIR or ~/.cache/kaboum)");
  check->add_flag("--no-cache", o->no_cache, "Do not read or write the decomposition cache");
  check->add_flag("--json", o->json, "Print the report as JSON");
  check->callback([o, exit_code] {
    *exit_code =
        internal::RunGuarded("kaboum robot check", [&] { return RunRobotCheckCommand(*o); });
  });
}

}  // namespace kaboum::client
