#include "kaboum/server/tamp_backend.h"

#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"
#include "kaboum/tamp/scene.h"

namespace kaboum::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using M = tamp::ActionBindingSpec::Motion;

// Simulated joint limits of TAMP robots (URDF velocity limits are not loaded).
constexpr double kSimMaxVelocity = 2.0;      // rad/s or m/s
constexpr double kSimMaxAcceleration = 4.0;  // rad/s² or m/s²

fs::path Canonical(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  return ec ? fs::absolute(p).lexically_normal() : c;
}

// Both canonical: `path` is `root` or below it.
bool IsInside(const fs::path& path, const fs::path& root) {
  const fs::path rel = path.lexically_relative(root);
  return !rel.empty() && *rel.begin() != "..";
}

std::string RootList(const std::vector<fs::path>& roots) {
  std::string list;
  for (const auto& r : roots) list += (list.empty() ? "" : ", ") + r.string();
  return "[" + list + "]";
}

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

json Xyz(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json ExecutionContext(const tamp::World& world) {
  const tamp::Scene& scene = world.scene();
  json robots = json::object(), locations = json::object(), objects = json::object(),
       regions = json::object();
  for (int r = 0; r < world.num_robots(); ++r) {
    const auto& q = world.home(r);
    const std::vector<double> home(q.data(), q.data() + q.size());
    const std::string& name = scene.robots[static_cast<std::size_t>(r)].name;
    robots[name] = {{"joints", home},
                    {"max_velocity", std::vector<double>(home.size(), kSimMaxVelocity)},
                    {"max_acceleration", std::vector<double>(home.size(), kSimMaxAcceleration)},
                    {"configs", json::object()},
                    {"at", name + "@home"}};
    locations[name + "@home"] = Xyz(world.ToolPose(r, q).translation());
  }
  for (const auto& l : scene.locations) locations[l.name] = Xyz(l.X_WL.translation());
  for (const auto& o : scene.objects) {
    if (o.location.empty()) {
      locations[o.name + "@start"] = Xyz(o.X_WO.translation());
      objects[o.name] = o.name + "@start";
    } else {
      objects[o.name] = o.location;
    }
  }
  for (const auto& region : scene.regions) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner(c & 1 ? 0.5 : -0.5, c & 2 ? 0.5 : -0.5, c & 4 ? 0.5 : -0.5);
      const Eigen::Vector3d p = region.X_WR * corner.cwiseProduct(region.size);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    regions[region.name] = {{"min", Xyz(lo)}, {"max", Xyz(hi)}};
  }
  return {{"world", {{"robots", robots}, {"locations", locations}, {"objects", objects},
                     {"regions", regions}}},
          {"actions", json::object()}};
}

// ---- the replay that gives each motion step its driver parts ----------------------------

struct ObjState {
  std::string type;
  tamp::Pose X_WO = tamp::Pose::Identity();
  int held_by = -1;
  std::string location;  // the simulated driver's location name ("" while held)
};

struct ReplayState {
  std::map<std::string, ObjState> objects;
  bool broken = false;  // a motion this replay does not model happened: no more parts
};

class MotionReplay {
 public:
  explicit MotionReplay(const tamp::World& world) : world_(world) {}

  ReplayState Initial() const {
    ReplayState s;
    for (const auto& o : world_.scene().objects) {
      s.objects[o.name] = {o.type, o.X_WO, -1, o.location.empty() ? o.name + "@start" : o.location};
    }
    return s;
  }

  // Applies one step; returns its parts, or null for a symbolic step (or a broken replay).
  json Step(ReplayState& s, const std::string& action, const std::vector<std::string>& args) const {
    const tamp::ActionBindingSpec* b = world_.scene().FindAction(action);
    if (!b || b->motion == M::kNone || s.broken) return nullptr;
    const bool modelled = b->motion == M::kPick || b->motion == M::kGrasp || b->motion == M::kPlace ||
                          b->motion == M::kTransfer || b->motion == M::kTransferUpright;
    auto arg = [&](int i) -> const std::string* {
      return i >= 0 && i < static_cast<int>(args.size()) ? &args[static_cast<std::size_t>(i)] : nullptr;
    };
    const std::string* object = arg(b->object_arg);
    auto it = object ? s.objects.find(*object) : s.objects.end();
    if (!modelled || it == s.objects.end()) {
      s.broken = true;
      return nullptr;
    }
    ObjState& o = it->second;
    std::vector<int> robots;
    if (const std::string* name = arg(b->robot_arg)) {
      robots.push_back(world_.FindRobot(*name));
    } else if (o.held_by >= 0) {
      robots.push_back(o.held_by);
    } else {
      for (int r = 0; r < world_.num_robots(); ++r) robots.push_back(r);
    }
    std::string to_name;
    std::optional<tamp::Pose> X_to;
    if (const std::string* l = arg(b->location_arg)) {
      if (const tamp::LocationSpec* loc = world_.scene().FindLocation(*l)) {
        to_name = *l;
        X_to = loc->X_WL;
      }
    }
    const bool needs_target = b->motion == M::kPlace || b->motion == M::kTransfer ||
                              b->motion == M::kTransferUpright;
    if (needs_target && !X_to) {
      s.broken = true;
      return nullptr;
    }
    // The first robot whose motion exists and is clear of the environment, as the
    // externs and tamp::ReplayPlan choose it.
    std::optional<tamp::Motion> motion;
    int robot = -1;
    auto motion_of = [&](int r) -> std::optional<tamp::Motion> {
      if (b->motion == M::kPick) return world_.PickMotion(r, o.type, o.X_WO);
      if (b->motion == M::kGrasp) return world_.GraspMotion(r, o.type, o.X_WO);
      if (b->motion == M::kPlace) return world_.PlaceMotion(r, o.type, *X_to);
      const auto mode = b->motion == M::kTransfer ? tamp::TransferMode::kJoint : tamp::TransferMode::kUpright;
      return world_.TransferMotion(r, o.type, o.X_WO, *X_to, mode);
    };
    for (int r : robots) {
      if (r < 0) continue;
      auto m = motion_of(r);
      if (m && !world_.MotionHitsEnvironment(*m)) {
        motion = std::move(m);
        robot = r;
        break;
      }
    }
    if (!motion || motion->waypoints.size() < 2) {
      s.broken = true;
      return nullptr;
    }
    const std::string robot_name = world_.scene().robots[static_cast<std::size_t>(robot)].name;
    const std::string grasp_at = o.location;
    json parts = Parts(*motion, robot_name, *object, grasp_at, to_name, b->drop);
    switch (b->motion) {
      case M::kPick:
      case M::kGrasp:
        o.held_by = robot;
        o.location.clear();
        break;
      case M::kPlace:
        o.held_by = -1;
        o.X_WO = *X_to;
        o.location = to_name;
        break;
      default: {  // transfers: where the object really lands (the last held waypoint)
        std::size_t last = 0;
        for (std::size_t i = 0; i < motion->held.size(); ++i)
          if (motion->held[i]) last = i + 1;
        if (last > 0) o.X_WO = world_.ToolPose(robot, motion->waypoints[last]) * motion->held[last - 1]->X_TO;
        o.held_by = -1;
        o.location = to_name;
        break;
      }
    }
    if (b->drop) s.objects.erase(it);
    return parts;
  }

 private:
  // Splits a motion where the held object changes: each part moves along its waypoints
  // (its start is where the previous part ended) and then closes or opens the gripper.
  static json Parts(const tamp::Motion& m, const std::string& robot, const std::string& object,
                    const std::string& grasp_at, const std::string& release_at, bool drop) {
    json parts = json::array();
    json path = json::array();
    const std::size_t n = m.waypoints.size();
    auto held = [&](std::size_t segment) { return segment < m.held.size() && m.held[segment].has_value(); };
    for (std::size_t k = 1; k < n; ++k) {
      const auto& q = m.waypoints[k];
      path.push_back(std::vector<double>(q.data(), q.data() + q.size()));
      const bool last = k + 1 == n;
      if (!last && held(k - 1) == held(k)) continue;
      json part = {{"robot", robot}, {"path", path}};
      if (last) {
        part["move_to"] = robot + "@home";
        if (drop && held(k - 1)) {
          part["grip"] = "open";
          part["object"] = object;
        }
      } else {
        part["move_to"] = held(k) ? grasp_at : (release_at.empty() ? grasp_at : release_at);
        part["grip"] = held(k) ? "close" : "open";
        part["object"] = object;
      }
      parts.push_back(std::move(part));
      path = json::array();
    }
    return parts;
  }

  const tamp::World& world_;
};

void Walk(const MotionReplay& replay, const json& node, ReplayState state, json& out, int depth) {
  if (depth > 10000) return;
  const std::string kind = node.value("kind", "");
  if (kind == "goal" || !node.contains("id")) return;
  const std::string id = node["id"];
  if (kind == "action" || kind == "sense") {
    json parts = replay.Step(state, node.value("action", ""),
                             node.value("args", std::vector<std::string>{}));
    if (!parts.is_null()) out[id] = std::move(parts);
  }
  if (kind == "action" && node.contains("next")) {
    Walk(replay, node["next"], std::move(state), out, depth + 1);
  } else if (kind == "sense" && node.contains("branches")) {
    for (const auto& [outcome, child] : node["branches"].items()) Walk(replay, child, state, out, depth + 1);
  }
}

}  // namespace

bool IsTampSceneDocument(const json& d) {
  return d.is_object() && d.contains("format") && d["format"] == kTampSceneFormat;
}

TampScene LoadTampScene(const json& doc, const std::vector<fs::path>& scene_roots) {
  if (!IsTampSceneDocument(doc)) {
    throw InvalidArgument(std::string("bad scene: expected \"format\": \"") + kTampSceneFormat + "\"");
  }
  static const std::set<std::string> kKeys = {"format", "dir", "scene", "name", "description"};
  for (const auto& [k, v] : doc.items()) {
    if (!kKeys.count(k)) {
      throw InvalidArgument("bad scene: unknown key '" + k + "' in a " + kTampSceneFormat +
                            " document, expected format, dir, scene, name, description");
    }
  }
  if (scene_roots.empty()) {
    throw InvalidArgument("bad scene: this kaboumd has no scene root for TAMP scenes "
                          "(configure scene_roots / --scene-root)");
  }
  std::vector<fs::path> roots;
  for (const auto& r : scene_roots) roots.push_back(Canonical(r));
  const std::string dir = doc.contains("dir") && doc["dir"].is_string() ? doc["dir"].get<std::string>() : "";
  if (doc.contains("dir") && !doc["dir"].is_string()) {
    throw InvalidArgument("bad scene: 'dir' is " + doc["dir"].dump().substr(0, 80) +
                          ", expected a folder name relative to the scene root");
  }
  const fs::path rel(dir);
  bool escapes = rel.is_absolute();
  for (const auto& part : rel) escapes = escapes || part == "..";
  const fs::path base = Canonical(roots.front() / rel);
  if (escapes || !IsInside(base, roots.front())) {
    throw InvalidArgument("bad scene: dir '" + dir + "' escapes the scene root " +
                          roots.front().string());
  }
  std::string text;
  if (doc.contains("scene") && doc["scene"].is_string()) {
    text = doc["scene"].get<std::string>();
  } else if (doc.contains("scene") && doc["scene"].is_object()) {
    text = doc["scene"].dump(2);
  } else {
    throw InvalidArgument("bad scene: a " + std::string(kTampSceneFormat) +
                          " document needs 'scene': the scene.json text or object");
  }
  TampScene out;
  out.source = base / "scene.json";
  out.scene_text = text;
  tamp::Scene scene = tamp::ParseScene(text, out.source);  // the loader's message, unchanged
  ContentHasher key;
  key.Add(doc.dump());
  for (const auto& r : scene.robots) {
    const fs::path urdf = Canonical(r.urdf);
    const fs::path package = urdf.parent_path().parent_path();
    bool inside = false;
    for (const auto& root : roots) inside = inside || (IsInside(urdf, root) && IsInside(package, root));
    if (!inside) {
      throw InvalidArgument("bad scene: " + r.field + "/urdf: robot '" + r.name + "' resolves to " +
                            urdf.string() + ", outside the scene roots " + RootList(roots) +
                            " (a URDF must lie at least one folder deep inside a root)");
    }
    key.Add(urdf.string()).Add(ReadBytes(urdf));
  }
  out.extern_cache_key = key.hex();
  out.world = std::make_shared<const tamp::World>(std::move(scene));
  out.execution = ExecutionContext(*out.world);
  return out;
}

json GeometryStatsToJson(const tamp::GeometryStats& g) {
  return {{"ik_calls", g.ik_calls},
          {"ik_s", g.ik_seconds},
          {"path_calls", g.path_calls},
          {"path_s", g.path_seconds},
          {"sweep_s", g.sweep_seconds},
          {"convex_bodies", g.convex_bodies},
          {"collision_checks", g.collision_checks},
          {"positive_checks", g.positive_checks},
          {"collision_s", g.collision_seconds},
          {"grasp_cache_hits", g.grasp_cache_hits},
          {"sweep_cache_hits", g.sweep_cache_hits},
          {"predicate_cache_hits", g.predicate_cache_hits}};
}

tamp::GeometryStats GeometryStatsDelta(const tamp::GeometryStats& a, const tamp::GeometryStats& b) {
  tamp::GeometryStats d;
  d.ik_calls = a.ik_calls - b.ik_calls;
  d.ik_seconds = a.ik_seconds - b.ik_seconds;
  d.path_calls = a.path_calls - b.path_calls;
  d.path_seconds = a.path_seconds - b.path_seconds;
  d.sweep_seconds = a.sweep_seconds - b.sweep_seconds;
  d.convex_bodies = a.convex_bodies - b.convex_bodies;
  d.collision_checks = a.collision_checks - b.collision_checks;
  d.positive_checks = a.positive_checks - b.positive_checks;
  d.collision_seconds = a.collision_seconds - b.collision_seconds;
  d.preprocessing_seconds = a.preprocessing_seconds;
  d.grasp_cache_hits = a.grasp_cache_hits - b.grasp_cache_hits;
  d.sweep_cache_hits = a.sweep_cache_hits - b.sweep_cache_hits;
  d.predicate_cache_hits = a.predicate_cache_hits - b.predicate_cache_hits;
  return d;
}

json MotionsForPlan(const tamp::World& world, const json& tree, std::span<const ExecutedAction> prefix) {
  const MotionReplay replay(world);
  ReplayState state = replay.Initial();
  for (const auto& step : prefix) replay.Step(state, step.action, step.args);
  json out = json::object();
  Walk(replay, tree, std::move(state), out, 0);
  return out;
}

void AttachMotions(std::vector<json>& branches, const json& motions) {
  if (!motions.is_object() || motions.empty()) return;
  for (auto& b : branches) {
    for (auto& step : b["steps"]) {
      const std::string id = step.value("node", "");
      if (motions.contains(id)) step["parts"] = motions[id];
    }
    if (b.contains("sense") && b["sense"].is_object()) {
      const std::string id = b["sense"].value("node", "");
      if (motions.contains(id)) b["sense"]["parts"] = motions[id];
    }
  }
}

}  // namespace kaboum::server
