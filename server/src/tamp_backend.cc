#include "kaboum/server/tamp_backend.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>

#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"
#include "kaboum/tamp/scene.h"
#include "kaboum/tamp/trajectory_export.h"

namespace kaboum::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Simulated joint limits of TAMP robots: the URDF's velocity limits, tamp's defaults where
// a joint has none (URDF gives no acceleration limits), as the offline trajectory export.
constexpr double kSimMaxVelocity = tamp::kDefaultMaxVelocity;
constexpr double kSimMaxAcceleration = tamp::kDefaultMaxAcceleration;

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
std::vector<double> Joints(const Eigen::VectorXd& q) { return {q.data(), q.data() + q.size()}; }

json ExecutionContext(const tamp::World& world) {
  const tamp::Scene& scene = world.scene();
  json robots = json::object(), locations = json::object(), objects = json::object(),
       regions = json::object();
  for (int r = 0; r < world.num_robots(); ++r) {
    const auto& q = world.home(r);
    const std::vector<double> home(q.data(), q.data() + q.size());
    const std::string& name = scene.robots[static_cast<std::size_t>(r)].name;
    std::vector<double> velocity = Joints(world.robot(r).velocity_limits());
    std::string unlimited;
    for (std::size_t d = 0; d < velocity.size(); ++d) {
      if (std::isfinite(velocity[d])) continue;
      velocity[d] = kSimMaxVelocity;
      const int joint = world.robot(r).joint_of_dof(static_cast<int>(d));
      unlimited += (unlimited.empty() ? "" : ", ") + world.robot(r).joints()[static_cast<std::size_t>(joint)].name;
    }
    if (!unlimited.empty()) {
      spdlog::info("TAMP scene {}: robot '{}' has no URDF velocity limit on joint(s) {}; the simulated "
                   "driver times them at {} rad/s (or m/s)",
                   scene.source.string(), name, unlimited, kSimMaxVelocity);
    }
    robots[name] = {{"joints", home},
                    {"max_velocity", velocity},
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

void AttachMotions(std::vector<json>& branches, const json& motions) {
  if (!motions.is_object() || motions.empty()) return;
  for (auto& b : branches) {
    for (auto& step : b["steps"]) {
      const std::string id = step.value("node", "");
      if (motions.contains(id)) {
        step["parts"] = motions[id];
        step["moves"] = true;  // the follower refuses to run it without its parts
      }
    }
    if (b.contains("sense") && b["sense"].is_object()) {
      const std::string id = b["sense"].value("node", "");
      if (motions.contains(id)) {
        b["sense"]["parts"] = motions[id];
        b["sense"]["moves"] = true;
      }
    }
  }
}

}  // namespace kaboum::server
