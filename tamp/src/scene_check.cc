#include "kaboum/tamp/scene_check.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "kaboum/common/file.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/predicates.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/state_map.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {
namespace {

// A JSON scanner that records where each value (and each member name) starts, by JSON
// pointer. It accepts what nlohmann accepts for scene files (the loader has already
// validated the text); on malformed text it stops and keeps what it has seen.
class Locator {
 public:
  explicit Locator(std::string_view text) : text_(text) {}

  bool Find(std::string_view pointer, bool member_name, std::size_t* offset) {
    target_ = pointer;
    member_name_ = member_name;
    found_ = false;
    pos_ = 0;
    std::string path;
    Value(path);
    if (found_) *offset = result_;
    return found_;
  }

 private:
  void Skip() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool Done() const { return found_ || failed_ || pos_ >= text_.size(); }

  // Reads a string token (pos_ at the opening quote) and returns its decoded text (escapes
  // other than \uXXXX decoded; \uXXXX kept as is, which scene names never use).
  std::string String() {
    std::string out;
    ++pos_;
    while (pos_ < text_.size() && text_[pos_] != '"') {
      if (text_[pos_] == '\\' && pos_ + 1 < text_.size()) {
        ++pos_;
        const char c = text_[pos_];
        out += c == 'n'   ? '\n'
               : c == 't' ? '\t'
               : c == 'r' ? '\r'
               : c == 'b' ? '\b'
               : c == 'f' ? '\f'
                          : c;
      } else {
        out += text_[pos_];
      }
      ++pos_;
    }
    ++pos_;
    return out;
  }

  static std::string Escape(const std::string& key) {
    std::string out;
    for (char c : key) {
      if (c == '~')
        out += "~0";
      else if (c == '/')
        out += "~1";
      else
        out += c;
    }
    return out;
  }

  void Value(const std::string& path) {
    Skip();
    if (pos_ >= text_.size()) {
      failed_ = true;
      return;
    }
    if (!member_name_ && path == target_) {
      found_ = true;
      result_ = pos_;
      return;
    }
    // A value whose pointer is not a prefix of the target holds nothing we look for.
    const bool inside = target_.substr(0, path.size()) == path &&
                        (target_.size() == path.size() || target_[path.size()] == '/');
    const char c = text_[pos_];
    if (c == '{') {
      ++pos_;
      Skip();
      if (pos_ < text_.size() && text_[pos_] == '}') {
        ++pos_;
        return;
      }
      while (!Done()) {
        Skip();
        if (pos_ >= text_.size() || text_[pos_] != '"') {
          failed_ = true;
          return;
        }
        const std::size_t key_at = pos_;
        const std::string child = path + "/" + Escape(String());
        if (member_name_ && inside && child == target_) {
          found_ = true;
          result_ = key_at;
          return;
        }
        Skip();
        if (pos_ >= text_.size() || text_[pos_] != ':') {
          failed_ = true;
          return;
        }
        ++pos_;
        Value(inside ? child : path + "/\x01");
        if (Done()) return;
        Skip();
        if (pos_ < text_.size() && text_[pos_] == ',') {
          ++pos_;
        } else if (pos_ < text_.size() && text_[pos_] == '}') {
          ++pos_;
          return;
        } else {
          failed_ = true;
          return;
        }
      }
    } else if (c == '[') {
      ++pos_;
      Skip();
      if (pos_ < text_.size() && text_[pos_] == ']') {
        ++pos_;
        return;
      }
      for (std::size_t i = 0; !Done(); ++i) {
        Value(inside ? path + "/" + std::to_string(i) : path + "/\x01");
        if (Done()) return;
        Skip();
        if (pos_ < text_.size() && text_[pos_] == ',') {
          ++pos_;
        } else if (pos_ < text_.size() && text_[pos_] == ']') {
          ++pos_;
          return;
        } else {
          failed_ = true;
          return;
        }
      }
    } else if (c == '"') {
      String();
    } else {
      while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) &&
             text_[pos_] != ',' && text_[pos_] != '}' && text_[pos_] != ']')
        ++pos_;
    }
  }

  std::string_view text_;
  std::string_view target_;
  bool member_name_ = false;
  bool found_ = false;
  bool failed_ = false;
  std::size_t pos_ = 0;
  std::size_t result_ = 0;
};

std::pair<std::size_t, std::size_t> LineColumn(std::string_view text, std::size_t offset) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string Quoted(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i ? (i + 1 == names.size() ? " or " : ", ") : "") + ("\"" + names[i] + "\"");
  return out;
}

// Which externs each action's precondition and effects call.
void ExternsOf(const planner::Term& t, std::set<int>* out) {
  if (t.kind == planner::Term::Kind::kExtern) out->insert(t.index);
  for (const auto& a : t.args) ExternsOf(a, out);
}
void ExternsOf(const planner::Atom& a, std::set<int>* out) {
  if (a.kind == planner::Atom::Kind::kExtern) out->insert(a.index);
  for (const auto& t : a.args) ExternsOf(t, out);
}
void ExternsOf(const planner::Formula& f, std::set<int>* out) {
  ExternsOf(f.atom, out);
  ExternsOf(f.term, out);
  for (const auto& c : f.children) ExternsOf(c, out);
}
void ExternsOf(const planner::Effect& e, std::set<int>* out) {
  ExternsOf(e.atom, out);
  ExternsOf(e.term, out);
  for (const auto& a : e.oneof) ExternsOf(a, out);
  ExternsOf(e.condition, out);
  for (const auto& c : e.children) ExternsOf(c, out);
}

// The arities each generic extern accepts (externs.h and state_map.h tables).
const std::map<std::string, std::vector<std::size_t>>& ExternArities() {
  static const std::map<std::string, std::vector<std::size_t>> kArities = {
      {"isReachable", {2, 3}},
      {"graspMotionCollides", {2, 5}},
      {"placeMotionCollides", {5}},
      {"includes", {2, 3}},
      {"canTransfer", {2}},
      {"canTransferUpright", {2}},
      {"transferCollides", {3}},
      {"transferUprightCollides", {3}},
      {"transferCollidesAt", {4}},
      {"transferUprightCollidesAt", {4}},
      {"canAssemble", {3}},
      {"canAssembleBimanual", {4}},
      {"canHandover", {3}},
      {"pick", {3}},
      {"place", {4}},
      {"move", {3}},
      {"handover", {4}},
      {"assemble", {4}},
      {"assembleBimanual", {5}},
  };
  return kArities;
}

bool IsStateExtern(const std::string& name) {
  const auto& names = StateExternNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Where `name` is declared in a .kab domain text: its first occurrence as a whole word
// after "externs:", else anywhere; offset into the text, or npos.
std::size_t FindDeclaration(std::string_view text, std::string_view name, std::size_t from) {
  auto word = [&](std::size_t i) {
    auto ident = [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    };
    return (i == 0 || !ident(text[i - 1])) &&
           (i + name.size() >= text.size() || !ident(text[i + name.size()]));
  };
  for (std::size_t i = text.find(name, from); i != std::string_view::npos;
       i = text.find(name, i + 1))
    if (word(i)) return i;
  return from ? FindDeclaration(text, name, 0) : std::string_view::npos;
}

}  // namespace

UnreachableLocation::UnreachableLocation(SceneFinding finding, std::vector<MotionFailure> failures)
    : InvalidArgument(ToString(finding)),
      finding_(std::move(finding)),
      failures_(std::move(failures)) {}

std::string ToString(const SceneFinding& f) {
  std::string out = f.where.ToString() + ": error: ";
  if (!f.pointer.empty()) out += f.pointer + ": ";
  out += f.message;
  if (!f.suggestion.empty()) out += " (" + f.suggestion + ")";
  return out;
}

std::optional<std::pair<std::size_t, std::size_t>> LocateJsonPointer(std::string_view json_text,
                                                                     std::string_view pointer,
                                                                     bool member_name) {
  Locator locator(json_text);
  std::size_t offset = 0;
  if (!locator.Find(pointer, member_name, &offset)) return std::nullopt;
  return LineColumn(json_text, offset);
}

std::vector<std::string> DidYouMean(std::string_view name,
                                    const std::vector<std::string>& candidates) {
  std::vector<std::string> out;
  const std::string lower = Lower(name);
  for (const auto& c : candidates)
    if (Lower(c) == lower && c != name) out.push_back(c);
  if (!out.empty()) return out;
  const std::size_t limit = std::max<std::size_t>(2, name.size() / 3);
  std::vector<std::pair<std::size_t, std::string>> ranked;
  for (const auto& c : candidates) {
    const std::size_t d = EditDistance(lower, Lower(c));
    if (d <= limit && c != name) ranked.emplace_back(d, c);
  }
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t i = 0; i < ranked.size() && i < 3; ++i) out.push_back(ranked[i].second);
  return out;
}

namespace internal {

SourceLocation SceneLocation(const Scene& scene, std::string_view scene_text,
                             const std::string& pointer, bool member_name) {
  SourceLocation where{scene.source.string(), 0, 0};
  if (const auto lc = LocateJsonPointer(scene_text, pointer, member_name)) {
    where.line = lc->first;
    where.column = lc->second;
  }
  return where;
}

}  // namespace internal

std::vector<SceneFinding> CheckActionBindings(const Scene& scene, std::string_view scene_text,
                                              const planner::Domain& domain) {
  std::vector<SceneFinding> out;
  std::vector<std::string> action_names;
  for (const auto& a : domain.actions) action_names.push_back(a.name);
  std::vector<std::string> bound;
  for (const auto& b : scene.actions) bound.push_back(b.action);
  bool stateful = false;
  for (const auto& e : domain.externs) stateful = stateful || IsStateExtern(e.name);

  for (const auto& b : scene.actions) {
    const std::string pointer = "/actions/" + b.action;
    const int index = domain.FindAction(b.action);
    if (index < 0) {
      SceneFinding f{"unknown_binding", pointer,
                     internal::SceneLocation(scene, scene_text, pointer, true),
                     "binding \"" + b.action + "\" names no action of domain " + domain.name, ""};
      const auto close = DidYouMean(b.action, action_names);
      f.suggestion = close.empty() ? "the domain's actions are " + Quoted(action_names)
                                   : "did you mean " + Quoted(close) + "? rename the key to \"" +
                                         close.front() + "\"";
      out.push_back(std::move(f));
      continue;
    }
    const planner::ActionDecl& action = domain.actions[index];
    const std::pair<const char*, int> args[] = {{"robot", b.robot_arg},
                                                {"object", b.object_arg},
                                                {"location", b.location_arg},
                                                {"parent", b.parent_arg},
                                                {"robot2", b.robot2_arg}};
    for (const auto& [field, arg] : args) {
      if (arg < action.num_parameters) continue;
      const std::string at = pointer + "/" + field;
      std::string params;
      for (int p = 0; p < action.num_parameters; ++p)
        params += (p ? ", " : "") + std::to_string(p) + " = " + action.variables[p].name;
      out.push_back(
          {"binding_argument", at, internal::SceneLocation(scene, scene_text, at, false),
           "argument " + std::to_string(arg) + " is beyond the " +
               std::to_string(action.num_parameters) + " parameters of action " + action.name,
           "use a 0-based parameter index: " + (params.empty() ? std::string("(none)") : params)});
    }
  }
  if (stateful) return out;
  for (const auto& action : domain.actions) {
    if (scene.FindAction(action.name)) continue;
    std::set<int> calls;
    ExternsOf(action.precondition, &calls);
    for (const auto& e : action.effects) ExternsOf(e, &calls);
    std::string geometric;
    for (int c : calls)
      if (c >= 0 && c < static_cast<int>(domain.externs.size()) &&
          domain.externs[c].name != "includes" && ExternArities().count(domain.externs[c].name))
        geometric = domain.externs[c].name;
    if (geometric.empty()) continue;
    SceneFinding f{"missing_binding", "/actions",
                   internal::SceneLocation(scene, scene_text, "/actions", false),
                   "action " + action.name + " calls the geometric extern " + geometric +
                       " but has no motion binding, so it would execute without moving anything",
                   ""};
    if (f.where.line == 0) f.where = internal::SceneLocation(scene, scene_text, "", false);
    const auto close = DidYouMean(action.name, bound);
    f.suggestion = !close.empty() && domain.FindAction(close.front()) < 0
                       ? "rename the binding \"" + close.front() + "\" to \"" + action.name + "\""
                       : "add \"" + action.name + "\": {\"motion\": ...} under /actions";
    out.push_back(std::move(f));
  }
  return out;
}

std::vector<SceneFinding> CheckExterns(const planner::Domain& domain, std::string_view domain_text,
                                       const std::filesystem::path& domain_file) {
  std::vector<SceneFinding> out;
  std::vector<std::string> known;
  for (const auto& [name, arities] : ExternArities()) known.push_back(name);
  const std::size_t section = domain_text.find("externs:");
  for (const auto& e : domain.externs) {
    SourceLocation where{domain_file.string(), 0, 0};
    const std::size_t at =
        FindDeclaration(domain_text, e.name, section == std::string_view::npos ? 0 : section);
    if (at != std::string_view::npos)
      std::tie(where.line, where.column) = LineColumn(domain_text, at);
    const auto it = ExternArities().find(e.name);
    if (it == ExternArities().end()) {
      const auto close = DidYouMean(e.name, known);
      out.push_back({"unknown_extern", "", where,
                     "extern " + e.name + " is not a generic extern (externs.h)",
                     close.empty() ? "the generic externs are listed in docs/own_robot.md"
                                   : "did you mean " + Quoted(close) + "?"});
      continue;
    }
    const std::size_t n = e.parameter_types.size();
    if (std::find(it->second.begin(), it->second.end(), n) != it->second.end()) continue;
    std::string allowed;
    for (std::size_t k = 0; k < it->second.size(); ++k)
      allowed += (k ? " or " : "") + std::to_string(it->second[k]);
    out.push_back({"extern_arity", "", where,
                   "extern " + e.name + " is declared with " + std::to_string(n) + " arguments",
                   "declare it with " + allowed + " arguments"});
  }
  return out;
}

namespace {

std::string Metres(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.3f", v);
  return b;
}

// The shape shrunk by t on every side (nullopt when nothing is left).
std::optional<Shape> Shrunk(Shape s, double t) {
  switch (s.kind) {
    case Shape::Kind::kBox:
      s.size -= Eigen::Vector3d::Constant(2 * t);
      break;
    case Shape::Kind::kCylinder:
      s.radius -= t;
      s.length -= 2 * t;
      break;
    case Shape::Kind::kSphere:
      s.radius -= t;
      break;
  }
  if (s.kind == Shape::Kind::kBox
          ? s.size.minCoeff() <= 0
          : (s.radius <= 0 || (s.kind == Shape::Kind::kCylinder && s.length <= 0)))
    return std::nullopt;
  return s;
}

bool ShrunkOverlap(const Shape& a, const Pose& X_a, const Shape& b, const Pose& X_b, double t) {
  const auto sa = Shrunk(a, t), sb = Shrunk(b, t);
  if (!sa || !sb) return false;
  const geometry::BoundedBody ba =
      geometry::MakeBoundedBody({geometry::ComputeConvexHull(ShapeMesh(*sa).vertices)});
  const geometry::BoundedBody bb =
      geometry::MakeBoundedBody({geometry::ComputeConvexHull(ShapeMesh(*sb).vertices)});
  return geometry::BodiesCollide(ba, X_a, bb, X_b);
}

// The overlap depth (m) of two shapes beyond kContactTolerance, or 0: the largest shrink
// t (bisection) at which they still overlap gives a depth of about 2 t.
double OverlapDepth(const Shape& a, const Pose& X_a, const Shape& b, const Pose& X_b) {
  if (!ShrunkOverlap(a, X_a, b, X_b, 0.5 * kContactTolerance)) return 0;
  double lo = 0.5 * kContactTolerance, hi = 2.0;
  for (int i = 0; i < 30; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ShrunkOverlap(a, X_a, b, X_b, mid) ? lo : hi) = mid;
  }
  return 2 * lo;
}

// The shape's bounding box in frame R when placed at X_WO.
std::pair<Eigen::Vector3d, Eigen::Vector3d> BoxIn(const Shape& shape, const Pose& X_WR,
                                                  const Pose& X_WO) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  const Pose X_RO = X_WR.inverse() * X_WO;
  for (const auto& v : ShapeMesh(shape).vertices) {
    const Eigen::Vector3d p = X_RO * v;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

}  // namespace

std::vector<SceneFinding> CheckSceneGeometry(const World& world, std::string_view scene_text) {
  std::vector<SceneFinding> out;
  const Scene& scene = world.scene();
  auto at = [&](const std::string& pointer) {
    return internal::SceneLocation(scene, scene_text, pointer, false);
  };
  std::vector<std::pair<std::string, PlacedObject>> placed;
  for (const auto& o : scene.objects) placed.push_back({o.name, {o.type, o.X_WO}});
  auto pose_pointer = [&](std::size_t i) {
    const std::string base = "/objects/" + std::to_string(i);
    return LocateJsonPointer(scene_text, base + "/pose") ? base + "/pose" : base;
  };

  // Home configurations.
  for (int r = 0; r < world.num_robots(); ++r) {
    Motion still;
    still.robot = r;
    still.waypoints = {world.home(r), world.home(r)};
    still.held = {std::nullopt};
    still.support = {false};
    still.stages = {MotionStage::kHome};
    bool hit = MotionCollides(world, still, MotionCheckRequest::Environment());
    for (const auto& o : scene.objects)
      hit = hit || MotionCollides(world, still, MotionCheckRequest::Object(o.type, o.X_WO));
    if (!hit) continue;
    const std::string field =
        scene.robots[r].field.empty() ? "/robots/" + std::to_string(r) : scene.robots[r].field;
    const auto f = ExplainCollision(world, still, placed);
    SceneFinding finding{"home_collision", field + "/home", at(field + "/home"),
                         "the home configuration of robot " + scene.robots[r].name + " collides" +
                             (f ? ": link " + f->link + " hits " + f->body : std::string()),
                         ""};
    if (finding.where.line == 0) finding.where = at(field);
    finding.suggestion = f ? "choose a home configuration with link " + f->link + " clear of " +
                                 f->body + " (every motion starts and ends at home)"
                           : "choose a home configuration clear of the obstacles";
    out.push_back(std::move(finding));
  }

  std::set<std::string> grasped;
  for (const auto& r : scene.robots)
    for (const auto& g : r.grasps) grasped.insert(g.object_type);
  // Objects placed by pose: some robot must be able to pick them.
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const ObjectSpec& o = scene.objects[i];
    // An object at a location is covered by the location's check; one of a type no robot
    // grasps is a fixture (an assembly base), never picked.
    if (!o.location.empty() || !grasped.count(o.type)) continue;
    std::optional<MotionFailure> why;
    bool any = false;
    for (int r = 0; r < world.num_robots() && !any; ++r) {
      const auto m = PickMotion(world, r, o.type, o.X_WO);
      any = m && !MotionCollides(world, *m, MotionCheckRequest::Environment());
      if (!any && !why)
        why = m ? CollisionFailure(world, *m, "the pick motion of " + o.name) : m.error();
    }
    if (any) continue;
    const std::string pointer = pose_pointer(i);
    SceneFinding f{
        "unreachable_object", pointer, at(pointer),
        "no robot can pick object " + o.name + (why ? ": " + Describe(*why) : std::string()), ""};
    f.failure = why;
    if (why && why->distance_m && *why->distance_m > 0)
      f.suggestion = "move " + o.name + " at least " + Metres(*why->distance_m) +
                     " m towards robot " + why->robot;
    else if (why && why->kind == MotionFailure::Kind::kCollision)
      f.suggestion =
          "move " + o.name + " or the obstacle so that " + why->link + " clears " + why->body;
    else
      f.suggestion = "move " + o.name + " within reach of a robot or add a grasp that works there";
    out.push_back(std::move(f));
  }

  // Interpenetration: object-object and object-static.
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const ObjectSpec& a = scene.objects[i];
    const Shape& sa = scene.object_types.at(a.type).shape;
    // On the object placed by pose if one is (a location is shared by other objects).
    auto report = [&](const std::string& other, double depth, std::size_t j) {
      const bool by_pose = j < scene.objects.size() && scene.objects[i].location.size() &&
                           scene.objects[j].location.empty();
      const std::size_t k = by_pose ? j : i;
      const std::string pointer = pose_pointer(k);
      const std::string name = scene.objects[k].name;
      const std::string against = by_pose ? "object " + a.name : other;
      out.push_back({"interpenetration", pointer, at(pointer),
                     "object " + name + " and " + against + " interpenetrate by about " +
                         Metres(depth) + " m",
                     "move " + name + " at least " + Metres(depth) + " m away from " + against});
    };
    for (std::size_t j = i + 1; j < scene.objects.size(); ++j) {
      const ObjectSpec& b = scene.objects[j];
      if (const double d = OverlapDepth(sa, a.X_WO, scene.object_types.at(b.type).shape, b.X_WO);
          d > 0)
        report("object " + b.name, d, j);
    }
    for (const auto& st : scene.statics)
      if (const double d = OverlapDepth(sa, a.X_WO, st.shape, st.X_WS); d > 0)
        report("static " + st.name, d, scene.objects.size());
  }

  // Regions: the object types some robot grasps, at each location inside the region, must
  // lie inside it once it is trimmed by ε on every side.
  std::set<std::string> sites;
  for (const auto& a : scene.assemblies) sites.insert(a.site);
  const double eps = scene.epsilon;
  for (std::size_t k = 0; k < scene.regions.size(); ++k) {
    const RegionSpec& region = scene.regions[k];
    const Eigen::Vector3d half = 0.5 * region.size;
    for (const auto& l : scene.locations) {
      const Eigen::Vector3d p = region.X_WR.inverse() * l.X_WL.translation();
      // Not a location of this region, or an assembly site (held in the air, not placed).
      if ((p.cwiseAbs() - half).maxCoeff() > 0 || sites.count(l.name)) continue;
      for (const auto& type : grasped) {
        if (Includes(world, region, type, l.X_WL)) continue;
        const auto [lo, hi] = BoxIn(scene.object_types.at(type).shape, region.X_WR, l.X_WL);
        std::string grow;
        const char* axes = "xyz";
        for (int d = 0; d < 3; ++d) {
          const double below = (-half[d] + eps) - lo[d], above = hi[d] - (half[d] - eps);
          if (below > 0)
            grow += std::string(grow.empty() ? "" : ", ") + "-" + axes[d] + " by " + Metres(below) +
                    " m";
          if (above > 0)
            grow += std::string(grow.empty() ? "" : ", ") + "+" + axes[d] + " by " + Metres(above) +
                    " m";
        }
        const std::string pointer = "/regions/" + std::to_string(k) + "/size";
        out.push_back({"region_too_small", pointer, at(pointer),
                       "an object of type " + type + " at location " + l.name +
                           " is not inside region " + region.name +
                           " once the region is trimmed by epsilon = " + Metres(eps) +
                           " m on every side (the includes extern never says \"inside\" within "
                           "epsilon of a face)",
                       "grow the region's faces (region frame): " +
                           (grow.empty() ? std::string("by epsilon") : grow)});
      }
    }
  }
  return out;
}

std::vector<SceneFinding> CheckScenario(const std::filesystem::path& dir) {
  const std::filesystem::path scene_path = dir / "scene.json", domain_path = dir / "domain.kab",
                              problem_path = dir / "problem.kab";
  const std::string scene_text = ReadFile(scene_path);
  const Scene scene = ParseScene(scene_text, scene_path);
  const std::string domain_text = ReadFile(domain_path);
  const planner::Task task = planner::ParseTask(domain_text, domain_path.string(),
                                                ReadFile(problem_path), problem_path.string());
  std::vector<SceneFinding> out = CheckActionBindings(scene, scene_text, *task.domain);
  for (auto& f : CheckExterns(*task.domain, domain_text, domain_path)) out.push_back(std::move(f));
  std::optional<World> world;
  try {
    world.emplace(scene);
  } catch (const UnreachableLocation& e) {
    // The World refuses the scene: its other geometric checks cannot run.
    out.push_back(e.finding());
    return out;
  }
  for (auto& f : CheckSceneGeometry(*world, scene_text)) out.push_back(std::move(f));
  return out;
}

}  // namespace kaboum::tamp
