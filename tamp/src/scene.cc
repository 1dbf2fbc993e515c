#include "kaboum/tamp/scene.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"
#include "kaboum/tamp/scene_check.h"
#include "kaboum/common/file.h"

namespace kaboum::tamp {
namespace {

using nlohmann::json;

// Walks the JSON tree keeping the JSON pointer of the current node so every error names
// the exact field.
class Reader {
 public:
  Reader(std::filesystem::path source, std::string_view text) : source_(std::move(source)), text_(text) {}

  // The error names the field's line and column, or its nearest enclosing value's (a
  // missing field's object).
  [[noreturn]] void Fail(const std::string& pointer, const std::string& message) const {
    throw ParseError(Locate(pointer), (pointer.empty() ? std::string("/") : pointer) + ": " + message);
  }

  // The file:line:column of the value at `pointer`, or of its nearest enclosing value.
  SourceLocation Locate(const std::string& pointer) const {
    SourceLocation where{source_.string(), 0, 0};
    for (std::string at = pointer;; at = at.substr(0, at.rfind('/'))) {
      if (const auto lc = LocateJsonPointer(text_, at)) {
        std::tie(where.line, where.column) = *lc;
        break;
      }
      if (at.empty()) break;
    }
    return where;
  }

  static std::string Dump(const json& j) {
    std::string s = j.dump();
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
  }

  const json& Member(const json& obj, const std::string& at, const char* key) const {
    if (!obj.contains(key)) Fail(at + "/" + key, "missing required field");
    return obj.at(key);
  }

  void ExpectObject(const json& j, const std::string& at,
                    std::initializer_list<const char*> allowed) const {
    if (!j.is_object()) Fail(at, "expected an object, got " + Dump(j));
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        Fail(at + "/" + it.key(), "unknown field (expected one of: " + list + ")");
      }
    }
  }

  double Number(const json& j, const std::string& at) const {
    if (!j.is_number()) Fail(at, "expected a number, got " + Dump(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) Fail(at, "expected a finite number, got " + Dump(j));
    return v;
  }

  double Positive(const json& j, const std::string& at) const {
    const double v = Number(j, at);
    if (!(v > 0)) Fail(at, "expected a number > 0, got " + Dump(j));
    return v;
  }

  int Int(const json& j, const std::string& at, int min_value) const {
    if (!j.is_number_integer()) Fail(at, "expected an integer, got " + Dump(j));
    const auto v = j.get<long long>();
    if (v < min_value || v > 1000000)
      Fail(at, "expected an integer in [" + std::to_string(min_value) + ", 1000000], got " +
                   Dump(j));
    return static_cast<int>(v);
  }

  std::string String(const json& j, const std::string& at) const {
    if (!j.is_string() || j.get<std::string>().empty())
      Fail(at, "expected a non-empty string, got " + Dump(j));
    return j.get<std::string>();
  }

  // A symbolic name: must be usable as a planner constant.
  std::string Name(const json& j, const std::string& at) const {
    std::string s = String(j, at);
    for (char c : s) {
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
        Fail(at, "expected a name of letters, digits, '_' or '-', got " + Dump(j));
    }
    if (!std::isalpha(static_cast<unsigned char>(s[0])))
      Fail(at, "expected a name starting with a letter, got " + Dump(j));
    return s;
  }

  Eigen::VectorXd Vector(const json& j, const std::string& at, int n) const {
    if (!j.is_array() || (n >= 0 && static_cast<int>(j.size()) != n))
      Fail(at, "expected an array of " + (n >= 0 ? std::to_string(n) : std::string("any")) +
                   " numbers, got " + Dump(j));
    Eigen::VectorXd v(static_cast<int>(j.size()));
    for (std::size_t i = 0; i < j.size(); ++i)
      v[static_cast<int>(i)] = Number(j[i], at + "/" + std::to_string(i));
    return v;
  }

  Pose ReadPose(const json& j, const std::string& at) const {
    ExpectObject(j, at, {"xyz", "rpy", "quat"});
    Pose X = Pose::Identity();
    if (j.contains("xyz")) X.translation() = Vector(j["xyz"], at + "/xyz", 3);
    if (j.contains("rpy") && j.contains("quat"))
      Fail(at, "give either rpy or quat, not both");
    if (j.contains("rpy")) {
      const Eigen::VectorXd r = Vector(j["rpy"], at + "/rpy", 3);
      X.linear() = (Eigen::AngleAxisd(r[2], Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(r[1], Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(r[0], Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    }
    if (j.contains("quat")) {
      const Eigen::VectorXd q = Vector(j["quat"], at + "/quat", 4);
      if (std::abs(q.norm() - 1.0) > 1e-6)
        Fail(at + "/quat", "expected a unit quaternion [w, x, y, z], norm is " +
                               std::to_string(q.norm()));
      X.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
    }
    return X;
  }

  Shape ReadShape(const json& j, const std::string& at) const {
    ExpectObject(j, at, {"box", "cylinder", "sphere"});
    if (j.size() != 1) Fail(at, "expected exactly one of box, cylinder, sphere");
    Shape s;
    if (j.contains("box")) {
      s.kind = Shape::Kind::kBox;
      const Eigen::VectorXd v = Vector(j["box"], at + "/box", 3);
      for (int i = 0; i < 3; ++i) {
        if (!(v[i] > 0))
          Fail(at + "/box/" + std::to_string(i), "expected a size > 0 (m), got " +
                                                     std::to_string(v[i]));
      }
      s.size = v;
    } else if (j.contains("cylinder")) {
      s.kind = Shape::Kind::kCylinder;
      const std::string c = at + "/cylinder";
      ExpectObject(j["cylinder"], c, {"radius", "length"});
      s.radius = Positive(Member(j["cylinder"], c, "radius"), c + "/radius");
      s.length = Positive(Member(j["cylinder"], c, "length"), c + "/length");
    } else {
      s.kind = Shape::Kind::kSphere;
      const std::string c = at + "/sphere";
      ExpectObject(j["sphere"], c, {"radius"});
      s.radius = Positive(Member(j["sphere"], c, "radius"), c + "/radius");
    }
    return s;
  }

  template <typename F>
  void Array(const json& obj, const std::string& at, const char* key, F&& each) const {
    if (!obj.contains(key)) return;
    const json& arr = obj.at(key);
    const std::string here = at + "/" + key;
    if (!arr.is_array()) Fail(here, "expected an array, got " + Dump(arr));
    for (std::size_t i = 0; i < arr.size(); ++i) each(arr[i], here + "/" + std::to_string(i));
  }

  const std::filesystem::path& source() const { return source_; }

 private:
  std::filesystem::path source_;
  std::string_view text_;
};

void Unique(const Reader& r, std::set<std::string>& names, const std::string& name,
            const std::string& at) {
  if (!names.insert(name).second)
    r.Fail(at, "duplicate symbolic name \"" + name + "\" (names of robots, objects, "
               "locations, regions and static obstacles must be distinct)");
}

// The transit settings of /sampling (motion between two configurations: direct joint
// interpolation, or a sampling-based planner when the direct motion collides).
void ParseTransit(const Reader& r, const json& s, SamplingSpec* sampling) {
  if (s.contains("transit")) {
    const std::string mode = r.String(s["transit"], "/sampling/transit");
    if (mode == "direct") sampling->transit = SamplingSpec::Transit::kDirect;
    else if (mode == "sampling") sampling->transit = SamplingSpec::Transit::kSampling;
    else r.Fail("/sampling/transit", "expected \"direct\" or \"sampling\", got " + Reader::Dump(s["transit"]));
  }
  if (s.contains("transit_planner")) {
    sampling->transit_planner = r.String(s["transit_planner"], "/sampling/transit_planner");
    if (sampling->transit_planner != "RRTConnect" && sampling->transit_planner != "RRT")
      r.Fail("/sampling/transit_planner",
             "expected \"RRTConnect\" or \"RRT\", got " + Reader::Dump(s["transit_planner"]));
  }
  if (s.contains("transit_time_limit"))
    sampling->transit_time_limit = r.Positive(s["transit_time_limit"], "/sampling/transit_time_limit");
  if (s.contains("transit_max_states"))
    sampling->transit_max_states = r.Int(s["transit_max_states"], "/sampling/transit_max_states", 1);
  if (s.contains("transit_simplify")) {
    if (!s["transit_simplify"].is_boolean())
      r.Fail("/sampling/transit_simplify", "expected true or false, got " + Reader::Dump(s["transit_simplify"]));
    sampling->transit_simplify = s["transit_simplify"].get<bool>();
  }
}

}  // namespace

const RobotSpec* Scene::FindRobot(const std::string& name) const {
  for (const auto& r : robots)
    if (r.name == name) return &r;
  return nullptr;
}
const ObjectSpec* Scene::FindObject(const std::string& name) const {
  for (const auto& o : objects)
    if (o.name == name) return &o;
  return nullptr;
}
const LocationSpec* Scene::FindLocation(const std::string& name) const {
  for (const auto& l : locations)
    if (l.name == name) return &l;
  return nullptr;
}
const ActionBindingSpec* Scene::FindAction(const std::string& name) const {
  for (const auto& a : actions)
    if (a.action == name) return &a;
  return nullptr;
}
const AssemblySpec* Scene::FindAssembly(const std::string& parent_type, const std::string& child_type) const {
  for (const auto& a : assemblies)
    if (a.parent_type == parent_type && a.child_type == child_type) return &a;
  return nullptr;
}
const RegionSpec* Scene::FindRegion(const std::string& name) const {
  for (const auto& g : regions)
    if (g.name == name) return &g;
  return nullptr;
}

Scene ParseScene(const std::string& json_text, const std::filesystem::path& source) {
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::parse_error& e) {
    // Convert the byte offset into line and column.
    std::size_t line = 1, column = 1;
    const std::size_t end = std::min<std::size_t>(e.byte, json_text.size());
    for (std::size_t i = 0; i + 1 < end; ++i) {
      if (json_text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    throw ParseError(SourceLocation{source.string(), line, column},
                     std::string("invalid JSON: ") + e.what());
  } catch (const json::exception& e) {
    // e.g. a number that overflows a double ("1e999"): not finite.
    throw ParseError(SourceLocation{source.string(), 0, 0},
                     std::string("invalid JSON (expected finite numbers): ") + e.what());
  }
  Reader r(source, json_text);
  Scene scene;
  scene.source = source;
  const std::filesystem::path base = source.has_parent_path() ? source.parent_path() : ".";
  r.ExpectObject(root, "",
                 {"format", "description", "epsilon", "sampling", "robots", "object_types",
                  "objects", "locations", "regions", "static", "assemblies", "actions"});
  if (root.contains("format") && root["format"] != "kaboum-scene/1")
    r.Fail("/format", "expected \"kaboum-scene/1\", got " + Reader::Dump(root["format"]));
  if (root.contains("epsilon")) scene.epsilon = r.Positive(root["epsilon"], "/epsilon");
  if (root.contains("sampling")) {
    const json& s = root["sampling"];
    r.ExpectObject(s, "/sampling",
                   {"seed", "ik_restarts", "placement_samples", "lift_height", "validation_step",
                    "handover_height", "handover_samples", "transit", "transit_planner",
                    "transit_time_limit", "transit_max_states", "transit_simplify"});
    if (s.contains("seed")) scene.sampling.seed = static_cast<unsigned>(r.Int(s["seed"], "/sampling/seed", 0));
    if (s.contains("ik_restarts"))
      scene.sampling.ik_restarts = r.Int(s["ik_restarts"], "/sampling/ik_restarts", 1);
    if (s.contains("placement_samples"))
      scene.sampling.placement_samples =
          r.Int(s["placement_samples"], "/sampling/placement_samples", 1);
    if (s.contains("lift_height"))
      scene.sampling.lift_height = r.Positive(s["lift_height"], "/sampling/lift_height");
    if (s.contains("handover_height"))
      scene.sampling.handover_height = r.Positive(s["handover_height"], "/sampling/handover_height");
    if (s.contains("handover_samples"))
      scene.sampling.handover_samples = r.Int(s["handover_samples"], "/sampling/handover_samples", 1);
    if (s.contains("validation_step"))
      scene.sampling.validation_step =
          r.Positive(s["validation_step"], "/sampling/validation_step");
    ParseTransit(r, s, &scene.sampling);
  }

  std::set<std::string> names;
  if (!root.contains("object_types")) r.Fail("/object_types", "missing required field");
  {
    const json& types = root["object_types"];
    if (!types.is_object()) r.Fail("/object_types", "expected an object of type definitions");
    for (auto it = types.begin(); it != types.end(); ++it) {
      const std::string at = "/object_types/" + it.key();
      ObjectTypeSpec t;
      t.name = r.Name(json(it.key()), at);
      r.ExpectObject(it.value(), at, {"shape", "tags"});
      t.shape = r.ReadShape(r.Member(it.value(), at, "shape"), at + "/shape");
      r.Array(it.value(), at, "tags",
              [&](const json& j, const std::string& p) { t.tags.push_back(r.Name(j, p)); });
      scene.object_types[t.name] = t;
    }
  }

  if (!root.contains("robots") || !root["robots"].is_array() || root["robots"].empty())
    r.Fail("/robots", "expected a non-empty array of robots (a scene needs at least one)");
  // The fields of one robot model (the entry itself or one of its "prefer" variants).
  auto read_model = [&](const json& j, const std::string& at, RobotSpec& robot) {
    const std::string urdf = r.String(r.Member(j, at, "urdf"), at + "/urdf");
    robot.urdf = std::filesystem::path(urdf).is_absolute() ? std::filesystem::path(urdf)
                                                           : base / urdf;
    robot.field = at;
    if (j.contains("base")) robot.X_WB = r.ReadPose(j["base"], at + "/base");
    if (j.contains("tool_link")) robot.tool_link = r.String(j["tool_link"], at + "/tool_link");
    if (j.contains("home")) {
      const Eigen::VectorXd q = r.Vector(j["home"], at + "/home", -1);
      robot.home.assign(q.data(), q.data() + q.size());
    }
    if (j.contains("limits")) {
      const json& lim = j["limits"];
      if (!lim.is_object()) r.Fail(at + "/limits", "expected an object {joint: [lower, upper]}");
      for (auto it = lim.begin(); it != lim.end(); ++it) {
        const Eigen::VectorXd v = r.Vector(it.value(), at + "/limits/" + it.key(), 2);
        if (v[0] > v[1])
          r.Fail(at + "/limits/" + it.key(), "lower limit exceeds upper limit");
        robot.limits[it.key()] = {v[0], v[1]};
      }
    }
    r.Array(j, at, "grasps", [&](const json& g, const std::string& gat) {
      r.ExpectObject(g, gat, {"object_type", "X_OT", "approach", "yaw_samples"});
      GraspSpec grasp;
      grasp.object_type = r.String(r.Member(g, gat, "object_type"), gat + "/object_type");
      if (!scene.object_types.count(grasp.object_type))
        r.Fail(gat + "/object_type", "unknown object type \"" + grasp.object_type +
                                         "\" (not defined under /object_types)");
      grasp.X_OT = r.ReadPose(r.Member(g, gat, "X_OT"), gat + "/X_OT");
      if (g.contains("approach")) grasp.approach = r.Vector(g["approach"], gat + "/approach", 3);
      if (g.contains("yaw_samples"))
        grasp.yaw_samples = r.Int(g["yaw_samples"], gat + "/yaw_samples", 1);
      robot.grasps.push_back(grasp);
    });
  };
  auto resolves = [&](const json& j, const std::string& at) {
    const std::filesystem::path p(r.String(r.Member(j, at, "urdf"), at + "/urdf"));
    return std::filesystem::exists(p.is_absolute() ? p : base / p);
  };
  r.Array(root, "", "robots", [&](const json& j, const std::string& at) {
    r.ExpectObject(j, at, {"name", "urdf", "base", "tool_link", "home", "grasps", "limits", "prefer"});
    RobotSpec robot;
    robot.name = r.Name(r.Member(j, at, "name"), at + "/name");
    Unique(r, names, robot.name, at + "/name");
    // "prefer": alternative models tried in order (e.g. a robot of ../shared/data); the
    // first whose URDF exists replaces the entry's own model fields, except "base" which
    // it inherits unless it gives its own.
    bool chosen = false;
    r.Array(j, at, "prefer", [&](const json& v, const std::string& vat) {
      r.ExpectObject(v, vat, {"urdf", "base", "tool_link", "home", "grasps", "limits"});
      if (chosen || !resolves(v, vat)) return;
      if (j.contains("base")) robot.X_WB = r.ReadPose(j["base"], at + "/base");
      read_model(v, vat, robot);
      chosen = true;
    });
    if (!chosen) {
      read_model(j, at, robot);
      if (!std::filesystem::exists(robot.urdf))
        throw IoError(source.string() + ": error: " + at + "/urdf: file not found: " +
                      robot.urdf.string());
    }
    scene.robots.push_back(std::move(robot));
  });

  r.Array(root, "", "locations", [&](const json& j, const std::string& at) {
    r.ExpectObject(j, at, {"name", "pose"});
    LocationSpec l;
    l.name = r.Name(r.Member(j, at, "name"), at + "/name");
    Unique(r, names, l.name, at + "/name");
    l.X_WL = r.ReadPose(r.Member(j, at, "pose"), at + "/pose");
    l.field = at + "/pose";
    l.where = r.Locate(l.field);
    scene.locations.push_back(l);
  });

  r.Array(root, "", "objects", [&](const json& j, const std::string& at) {
    r.ExpectObject(j, at, {"name", "type", "pose", "location"});
    ObjectSpec o;
    o.name = r.Name(r.Member(j, at, "name"), at + "/name");
    Unique(r, names, o.name, at + "/name");
    o.type = r.String(r.Member(j, at, "type"), at + "/type");
    if (!scene.object_types.count(o.type))
      r.Fail(at + "/type", "unknown object type \"" + o.type + "\" (not defined under /object_types)");
    if (j.contains("location")) {
      o.location = r.String(j["location"], at + "/location");
      const LocationSpec* l = scene.FindLocation(o.location);
      if (!l) r.Fail(at + "/location", "unknown location \"" + o.location + "\"");
      if (j.contains("pose")) r.Fail(at, "give either pose or location, not both");
      o.X_WO = l->X_WL;
    } else {
      o.X_WO = r.ReadPose(r.Member(j, at, "pose"), at + "/pose");
    }
    scene.objects.push_back(o);
  });

  r.Array(root, "", "regions", [&](const json& j, const std::string& at) {
    r.ExpectObject(j, at, {"name", "pose", "size"});
    RegionSpec g;
    g.name = r.Name(r.Member(j, at, "name"), at + "/name");
    Unique(r, names, g.name, at + "/name");
    g.X_WR = r.ReadPose(r.Member(j, at, "pose"), at + "/pose");
    g.size = r.Vector(r.Member(j, at, "size"), at + "/size", 3);
    for (int i = 0; i < 3; ++i) {
      if (!(g.size[i] > 0))
        r.Fail(at + "/size/" + std::to_string(i),
               "region has zero volume: expected every extent > 0 (m), got " +
                   std::to_string(g.size[i]));
    }
    scene.regions.push_back(g);
  });

  r.Array(root, "", "static", [&](const json& j, const std::string& at) {
    r.ExpectObject(j, at, {"name", "shape", "pose"});
    StaticSpec s;
    s.name = r.Name(r.Member(j, at, "name"), at + "/name");
    Unique(r, names, s.name, at + "/name");
    s.shape = r.ReadShape(r.Member(j, at, "shape"), at + "/shape");
    if (j.contains("pose")) s.X_WS = r.ReadPose(j["pose"], at + "/pose");
    scene.statics.push_back(s);
  });

  r.Array(root, "", "assemblies", [&](const json& j, const std::string& at) {
    r.ExpectObject(j, at, {"parent_type", "child_type", "X_PC", "site"});
    AssemblySpec a;
    a.parent_type = r.String(r.Member(j, at, "parent_type"), at + "/parent_type");
    a.child_type = r.String(r.Member(j, at, "child_type"), at + "/child_type");
    if (!scene.object_types.count(a.parent_type))
      r.Fail(at + "/parent_type", "unknown object type \"" + a.parent_type + "\"");
    if (!scene.object_types.count(a.child_type))
      r.Fail(at + "/child_type", "unknown object type \"" + a.child_type + "\"");
    a.X_PC = r.ReadPose(r.Member(j, at, "X_PC"), at + "/X_PC");
    if (j.contains("site")) {
      a.site = r.String(j["site"], at + "/site");
      if (!scene.FindLocation(a.site))
        r.Fail(at + "/site", "unknown location \"" + a.site + "\" (not defined under /locations)");
    }
    scene.assemblies.push_back(a);
  });
  if (root.contains("actions")) {
    const json& acts = root["actions"];
    if (!acts.is_object()) r.Fail("/actions", "expected an object mapping action names to motions");
    for (auto it = acts.begin(); it != acts.end(); ++it) {
      const std::string at = "/actions/" + it.key();
      const json& j = it.value();
      r.ExpectObject(j, at, {"motion", "robot", "object", "location", "then", "parent", "robot2"});
      ActionBindingSpec a;
      a.action = it.key();
      const std::string motion = r.String(r.Member(j, at, "motion"), at + "/motion");
      using M = ActionBindingSpec::Motion;
      static const std::map<std::string, M> kMotions = {
          {"none", M::kNone},         {"pick", M::kPick},         {"place", M::kPlace},
          {"grasp", M::kGrasp},       {"transfer", M::kTransfer}, {"transfer_upright", M::kTransferUpright},
          {"return", M::kReturn},     {"assemble", M::kAssemble}, {"assemble_bimanual", M::kAssembleBimanual},
          {"handover", M::kHandover}};
      const auto m = kMotions.find(motion);
      if (m == kMotions.end())
        r.Fail(at + "/motion", "unknown motion \"" + motion +
                                   "\" (expected none, pick, place, grasp, transfer, transfer_upright, "
                                   "return, assemble, assemble_bimanual, handover)");
      a.motion = m->second;
      if (j.contains("robot")) a.robot_arg = r.Int(j["robot"], at + "/robot", 0);
      if (j.contains("object")) a.object_arg = r.Int(j["object"], at + "/object", 0);
      if (j.contains("location")) a.location_arg = r.Int(j["location"], at + "/location", 0);
      if (j.contains("parent")) a.parent_arg = r.Int(j["parent"], at + "/parent", 0);
      if (j.contains("robot2")) a.robot2_arg = r.Int(j["robot2"], at + "/robot2", 0);
      if ((a.motion == M::kAssemble || a.motion == M::kAssembleBimanual) && a.parent_arg < 0)
        r.Fail(at + "/parent", "missing required field (the argument naming the receiving object)");
      if ((a.motion == M::kAssembleBimanual || a.motion == M::kHandover) &&
          (a.robot_arg < 0 || a.robot2_arg < 0))
        r.Fail(at + (a.robot_arg < 0 ? "/robot" : "/robot2"),
               "missing required field (this motion needs both robots named)");
      if (j.contains("then")) {
        if (j["then"] != "drop") r.Fail(at + "/then", "expected \"drop\", got " + Reader::Dump(j["then"]));
        a.drop = true;
      }
      if (a.motion != M::kNone && a.object_arg < 0)
        r.Fail(at + "/object", "missing required field (the argument naming the object)");
      if ((a.motion == M::kPlace || a.motion == M::kTransfer || a.motion == M::kTransferUpright) &&
          a.location_arg < 0)
        r.Fail(at + "/location", "missing required field (the argument naming the destination)");
      scene.actions.push_back(a);
    }
  }
  return scene;
}

Scene LoadScene(const std::filesystem::path& path) {
  return ParseScene(ReadFile(path), path);
}

}  // namespace kaboum::tamp
