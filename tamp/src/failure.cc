#include "kaboum/tamp/failure.h"

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <utility>

#include "kaboum/common/error.h"

namespace kaboum::tamp {
namespace {

constexpr std::array<std::pair<MotionStage, std::string_view>, 12> kStages{{
    {MotionStage::kUnknown, "unknown"},
    {MotionStage::kGrasp, "grasp"},
    {MotionStage::kPreGrasp, "pre-grasp"},
    {MotionStage::kLift, "lift"},
    {MotionStage::kTransit, "transit"},
    {MotionStage::kPlace, "place"},
    {MotionStage::kRetreat, "retreat"},
    {MotionStage::kTransfer, "transfer"},
    {MotionStage::kPresent, "present"},
    {MotionStage::kHandover, "handover"},
    {MotionStage::kAssemble, "assemble"},
    {MotionStage::kHome, "home"},
}};

constexpr std::array<std::pair<MotionFailure::Kind, std::string_view>, 6> kKinds{{
    {MotionFailure::Kind::kUnreachable, "unreachable"},
    {MotionFailure::Kind::kJointLimit, "joint_limit"},
    {MotionFailure::Kind::kJointJump, "joint_jump"},
    {MotionFailure::Kind::kCollision, "collision"},
    {MotionFailure::Kind::kNoCandidate, "no_candidate"},
    {MotionFailure::Kind::kNotDefined, "not_defined"},
}};

template <class E, std::size_t N>
std::string_view Name(const std::array<std::pair<E, std::string_view>, N>& table, E value) {
  for (const auto& [v, name] : table)
    if (v == value) return name;
  return table.front().second;
}

template <class E, std::size_t N>
Expected<E, Failure> Parse(const std::array<std::pair<E, std::string_view>, N>& table,
                           std::string_view text, const char* what) {
  for (const auto& [v, name] : table)
    if (name == text) return v;
  std::string names;
  for (const auto& [v, name] : table) names += (names.empty() ? "" : ", ") + std::string(name);
  return MakeFailure(std::string("unknown_") + what, std::string("unknown ") + what + " '" +
                                                         std::string(text) + "' (expected one of " +
                                                         names + ")");
}

}  // namespace

std::string_view ToString(MotionStage stage) { return Name(kStages, stage); }
Expected<MotionStage, Failure> ParseMotionStage(std::string_view text) {
  return Parse(kStages, text, "stage");
}
std::string_view ToString(MotionFailure::Kind kind) { return Name(kKinds, kind); }
Expected<MotionFailure::Kind, Failure> ParseMotionFailureKind(std::string_view text) {
  return Parse(kKinds, text, "kind");
}

std::string Describe(const MotionFailure& f) {
  std::string out = std::string(ToString(f.stage)) + ": " + f.message;
  std::string details;
  auto add = [&](const std::string& s) { details += (details.empty() ? "" : ", ") + s; };
  if (!f.robot.empty() && f.message.find(f.robot) == std::string::npos) add("robot " + f.robot);
  if (!f.link.empty() && f.message.find(f.link) == std::string::npos) add("link " + f.link);
  if (!f.body.empty() && f.message.find(f.body) == std::string::npos) add("hits " + f.body);
  if (f.waypoint >= 0 && f.message.find("waypoint") == std::string::npos)
    add("waypoint " + std::to_string(f.waypoint));
  if (f.distance_m && *f.distance_m > 0 && f.message.find(" beyond ") == std::string::npos) {
    char b[64];
    std::snprintf(b, sizeof(b), "%.3f m beyond the workspace", *f.distance_m);
    add(b);
  }
  if (!f.joint.empty() && f.message.find(f.joint) == std::string::npos)
    add("joint " + f.joint + " at its limit");
  if (!details.empty()) out += " (" + details + ")";
  return out;
}

std::string MotionFailureToJson(const MotionFailure& f) {
  nlohmann::json j;
  j["stage"] = std::string(ToString(f.stage));
  j["kind"] = std::string(ToString(f.kind));
  if (!f.robot.empty()) j["robot"] = f.robot;
  if (!f.object.empty()) j["object"] = f.object;
  if (!f.link.empty()) j["link"] = f.link;
  if (!f.body.empty()) j["body"] = f.body;
  if (f.waypoint >= 0) j["waypoint"] = f.waypoint;
  if (f.distance_m) j["distance_m"] = *f.distance_m;
  if (!f.joint.empty()) j["joint"] = f.joint;
  j["message"] = f.message;
  return j.dump();
}

MotionFailure MotionFailureFromJson(std::string_view text) {
  const SourceLocation where{"motion failure", 1, 1};
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object())
    throw ParseError(where, "expected a JSON object, got " + std::string(text.substr(0, 60)));
  MotionFailure f;
  auto str = [&](const char* key, std::string& out) {
    if (!j.contains(key)) return;
    if (!j[key].is_string())
      throw ParseError(where, std::string("/") + key + ": expected a string");
    out = j[key].get<std::string>();
  };
  std::string stage, kind;
  str("stage", stage);
  str("kind", kind);
  const auto s = ParseMotionStage(stage);
  if (!s) throw ParseError(where, "/stage: " + s.error().message);
  const auto k = ParseMotionFailureKind(kind);
  if (!k) throw ParseError(where, "/kind: " + k.error().message);
  f.stage = *s;
  f.kind = *k;
  str("robot", f.robot);
  str("object", f.object);
  str("link", f.link);
  str("body", f.body);
  str("joint", f.joint);
  str("message", f.message);
  if (j.contains("waypoint")) {
    if (!j["waypoint"].is_number_integer())
      throw ParseError(where, "/waypoint: expected an integer");
    f.waypoint = j["waypoint"].get<int>();
  }
  if (j.contains("distance_m")) {
    if (!j["distance_m"].is_number()) throw ParseError(where, "/distance_m: expected a number");
    f.distance_m = j["distance_m"].get<double>();
  }
  return f;
}

bool operator==(const MotionFailure& a, const MotionFailure& b) {
  return a.stage == b.stage && a.kind == b.kind && a.robot == b.robot && a.object == b.object &&
         a.link == b.link && a.body == b.body && a.waypoint == b.waypoint &&
         a.distance_m == b.distance_m && a.joint == b.joint && a.message == b.message;
}

}  // namespace kaboum::tamp
