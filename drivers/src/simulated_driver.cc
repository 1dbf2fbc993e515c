#include "kaboum/drivers/simulated_driver.h"

#include <cmath>
#include <thread>

#include "kaboum/common/error.h"

namespace kaboum::drivers {
namespace {

using nlohmann::json;

std::array<double, 3> Vec3(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() ||
      !j[2].is_number()) {
    throw InvalidArgument("simulated world: " + what + " is '" + j.dump() +
                          "', expected [x, y, z] in metres");
  }
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

std::vector<double> Numbers(const json& j, const std::string& what) {
  if (!j.is_array()) {
    throw InvalidArgument("simulated world: " + what + " is '" + j.dump() +
                          "', expected an array of numbers");
  }
  std::vector<double> out;
  for (const auto& v : j) {
    if (!v.is_number()) {
      throw InvalidArgument("simulated world: " + what + " contains '" + v.dump() +
                            "', expected numbers");
    }
    out.push_back(v.get<double>());
  }
  return out;
}

const json& ObjectOr(const json& parent, const char* key) {
  static const json kEmpty = json::object();
  if (!parent.contains(key)) return kEmpty;
  if (!parent[key].is_object()) {
    throw InvalidArgument(std::string("simulated world: '") + key + "' must be an object");
  }
  return parent[key];
}

}  // namespace

SimulatedDriver::SimulatedDriver(const json& world, const json& hidden,
                                 SimulatedDriverOptions options)
    : options_(options) {
  if (!(options.time_scale >= 0.0) || !(options.control_rate_hz > 0.0)) {
    throw InvalidArgument("SimulatedDriver: time_scale must be >= 0 and control_rate_hz > 0");
  }
  if (!world.is_object()) throw InvalidArgument("simulated world: expected a JSON object");
  for (const auto& [name, loc] : ObjectOr(world, "locations").items()) {
    locations_[name] = Vec3(loc, "location '" + name + "'");
  }
  for (const auto& [name, r] : ObjectOr(world, "robots").items()) {
    Robot robot;
    robot.joints = Numbers(r.value("joints", json::array()), "robot '" + name + "' joints");
    if (robot.joints.empty()) {
      throw InvalidArgument("simulated world: robot '" + name + "' has no joints");
    }
    const std::size_t n = robot.joints.size();
    robot.limits.max_velocity = r.contains("max_velocity")
                                    ? Numbers(r["max_velocity"], name + " max_velocity")
                                    : std::vector<double>(n, 1.0);
    robot.limits.max_acceleration = r.contains("max_acceleration")
                                        ? Numbers(r["max_acceleration"], name + " max_acceleration")
                                        : std::vector<double>(n, 2.0);
    for (const auto& [loc, q] : ObjectOr(r, "configs").items()) {
      robot.configs[loc] = Numbers(q, "robot '" + name + "' config '" + loc + "'");
      if (robot.configs[loc].size() != n) {
        throw InvalidArgument("simulated world: robot '" + name + "' config '" + loc + "' has " +
                              std::to_string(robot.configs[loc].size()) + " joints, expected " +
                              std::to_string(n));
      }
    }
    robot.at = r.value("at", "");
    robots_[name] = std::move(robot);
  }
  for (const auto& [name, where] : ObjectOr(world, "objects").items()) {
    if (!where.is_string() || !locations_.count(where.get<std::string>())) {
      throw InvalidArgument("simulated world: object '" + name + "' is at '" + where.dump() +
                            "', expected the name of a location");
    }
    Object o;
    o.location = where.get<std::string>();
    o.position = locations_[o.location];
    objects_[name] = o;
  }
  for (const auto& [name, box] : ObjectOr(world, "regions").items()) {
    Region region;
    region.min = Vec3(box.value("min", json()), "region '" + name + "' min");
    region.max = Vec3(box.value("max", json()), "region '" + name + "' max");
    regions_[name] = region;
  }
  sensors_ = ObjectOr(world, "sensors");
  if (!hidden.is_null() && !hidden.is_object()) {
    throw InvalidArgument("hidden world: expected a JSON object, got '" + hidden.dump() + "'");
  }
  if (hidden.is_object()) {
    facts_ = ObjectOr(hidden, "facts");
    weights_ = ObjectOr(hidden, "weights");
    for (const char* key : {"fail", "fail_once"}) {
      const json list = hidden.value(key, json::array());
      if (!list.is_array())
        throw InvalidArgument(std::string("hidden world: '") + key + "' must list step labels");
      for (const auto& f : list) {
        if (!f.is_string())
          throw InvalidArgument(std::string("hidden world: '") + key + "' must list step labels");
        (std::string(key) == "fail" ? fail_ : fail_once_).insert(f.get<std::string>());
      }
    }
    const json slip = hidden.value("slip", json::array());
    if (!slip.is_array()) throw InvalidArgument("hidden world: 'slip' must list object names");
    for (const auto& o : slip) {
      if (!o.is_string() || !objects_.count(o.get<std::string>()))
        throw InvalidArgument("hidden world: 'slip' lists '" + o.dump() +
                              "', expected an object of the world");
      slip_.insert(o.get<std::string>());
    }
  }
}

SimulatedDriver::Robot& SimulatedDriver::RobotOrThrow(const std::string& name) {
  auto it = robots_.find(name);
  if (it == robots_.end()) {
    throw InvalidArgument("simulated driver: unknown robot '" + name + "'");
  }
  return it->second;
}

DriverResult SimulatedDriver::Start() {
  std::lock_guard lock(mutex_);
  started_ = true;
  return Done{};
}

DriverResult SimulatedDriver::BeginStep(const std::string& label) {
  if (fail_.count(label)) return DriverFailure("hidden world: step " + label + " fails");
  std::lock_guard lock(mutex_);
  if (fail_once_.erase(label))
    return DriverFailure("hidden world: step " + label + " fails (once)");
  return Done{};
}

void SimulatedDriver::Stop() {
  std::lock_guard lock(mutex_);
  started_ = false;
}

DriverState SimulatedDriver::ReadState() const {
  std::lock_guard lock(mutex_);
  DriverState s;
  for (const auto& [name, r] : robots_) {
    s.joints[name] = r.joints;
    s.holding[name] = r.holding;
  }
  for (const auto& [name, o] : objects_) s.objects[name] = o.position;
  return s;
}

JointLimits SimulatedDriver::Limits(const std::string& robot) const {
  std::lock_guard lock(mutex_);
  auto it = robots_.find(robot);
  if (it == robots_.end()) throw InvalidArgument("simulated driver: unknown robot '" + robot + "'");
  return it->second.limits;
}

void SimulatedDriver::DefineLocation(const std::string& name,
                                     const std::array<double, 3>& position) {
  std::lock_guard lock(mutex_);
  locations_[name] = position;
}

std::optional<std::vector<double>> SimulatedDriver::ConfigAt(const std::string& robot,
                                                             const std::string& location) const {
  std::lock_guard lock(mutex_);
  auto it = robots_.find(robot);
  if (it == robots_.end()) return std::nullopt;
  auto c = it->second.configs.find(location);
  if (c == it->second.configs.end()) return std::nullopt;
  return c->second;
}

DriverResult SimulatedDriver::ExecuteTrajectory(const std::string& robot_name,
                                                const QuinticTrajectory& trajectory,
                                                const std::string& target,
                                                const ProgressFn& progress,
                                                const StopFn& should_stop) {
  std::array<double, 3> from{}, to{};
  std::string held;
  {
    std::lock_guard lock(mutex_);
    if (!started_) return DriverFailure("simulated driver not started");
    Robot& robot = RobotOrThrow(robot_name);
    if (trajectory.num_joints() != robot.joints.size()) {
      return DriverFailure("trajectory has " + std::to_string(trajectory.num_joints()) +
                           " joints, robot '" + robot_name + "' has " +
                           std::to_string(robot.joints.size()));
    }
    held = robot.holding;
    if (!held.empty()) from = objects_[held].position;
    to = from;
    if (!target.empty()) {
      auto l = locations_.find(target);
      if (l == locations_.end()) return DriverFailure("unknown location '" + target + "'");
      to = l->second;
    }
  }
  const double dt = 1.0 / options_.control_rate_hz;
  const double total = trajectory.duration();
  auto wall = std::chrono::steady_clock::now();
  for (double t = 0.0;; t = std::min(total, t + dt)) {
    if (should_stop && should_stop()) {
      Stop();
      return DriverFailure("motion stopped at t = " + std::to_string(t) + " s");
    }
    {
      std::lock_guard lock(mutex_);
      Robot& robot = robots_[robot_name];
      robot.joints = trajectory.Position(t);
      if (!held.empty()) {
        const double s = trajectory.Phase(t);
        for (int k = 0; k < 3; ++k) objects_[held].position[k] = from[k] + (to[k] - from[k]) * s;
        MoveAssembledParts(held, nullptr);
      }
    }
    if (progress) progress(total > 0.0 ? t / total : 1.0);
    if (t >= total) break;
    if (options_.time_scale > 0.0) {
      // Pace the simulation against the wall clock (this is the simulated robot's speed).
      wall += std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 * dt / options_.time_scale));
      std::this_thread::sleep_until(wall);
    }
  }
  std::lock_guard lock(mutex_);
  Robot& robot = robots_[robot_name];
  if (!target.empty()) robot.at = target;
  if (!held.empty()) {
    static const std::string kNowhere;
    objects_[held].location.clear();
    MoveAssembledParts(held, &kNowhere);
  }
  return Done{};
}

DriverResult SimulatedDriver::Gripper(const std::string& robot_name, bool close,
                                      const std::string& object) {
  std::lock_guard lock(mutex_);
  if (!started_) return DriverFailure("simulated driver not started");
  Robot& robot = RobotOrThrow(robot_name);
  auto o = objects_.find(object);
  if (o == objects_.end()) return DriverFailure("unknown object '" + object + "'");
  if (close) {
    if (!robot.holding.empty()) {
      return DriverFailure(robot_name + " already holds " + robot.holding);
    }
    if (!o->second.held_by.empty()) {
      // A handover: the other robot lets go where this one grips.
      auto giver = robots_.find(o->second.held_by);
      if (giver == robots_.end() || giver->second.at != robot.at || robot.at.empty()) {
        return DriverFailure(object + " is held by " + o->second.held_by);
      }
      giver->second.holding.clear();
      robot.holding = object;
      o->second.held_by = robot_name;
      return Done{};
    }
    if (!o->second.assembled_into.empty()) {
      return DriverFailure(object + " is assembled into " + o->second.assembled_into);
    }
    if (o->second.location != robot.at) {
      return DriverFailure(robot_name + " is at '" + robot.at + "' but " + object + " is at '" +
                           o->second.location + "'");
    }
    if (slip_.count(object)) {  // the gripper closes, the object slips out and stays
      robot.slipped = object;
      return Done{};
    }
    robot.holding = object;
    o->second.held_by = robot_name;
    return Done{};
  }
  if (robot.holding.empty() && robot.slipped == object) {  // it slipped out when gripped
    robot.slipped.clear();
    return Done{};
  }
  if (robot.holding != object) {
    return DriverFailure(robot_name + " does not hold " + object);
  }
  robot.holding.clear();
  o->second.held_by.clear();
  o->second.location = robot.at;
  if (auto l = locations_.find(robot.at); l != locations_.end()) o->second.position = l->second;
  MoveAssembledParts(object, nullptr);
  return Done{};
}

DriverResult SimulatedDriver::Assemble(const std::string& object, const std::string& parent,
                                       const std::array<double, 3>& p_PO_W) {
  std::lock_guard lock(mutex_);
  auto o = objects_.find(object);
  if (o == objects_.end()) return DriverFailure("cannot assemble unknown object '" + object + "'");
  if (!objects_.count(parent)) {
    return DriverFailure("cannot assemble " + object + " into unknown object '" + parent + "'");
  }
  if (!o->second.held_by.empty()) {
    return DriverFailure("cannot assemble " + object + ": " + o->second.held_by + " holds it");
  }
  if (!o->second.assembled_into.empty()) {
    return DriverFailure(object + " is already assembled into " + o->second.assembled_into);
  }
  // The parent must not be the object or one of its parts (a cycle would never move).
  for (std::string p = parent; !p.empty(); p = objects_.at(p).assembled_into) {
    if (p == object)
      return DriverFailure("cannot assemble " + object + " into its own part " + parent);
  }
  for (double v : p_PO_W) {
    if (!std::isfinite(v)) return DriverFailure("assembly offset of " + object + " is not finite");
  }
  o->second.assembled_into = parent;
  o->second.offset = p_PO_W;
  MoveAssembledParts(parent, nullptr);
  return Done{};
}

void SimulatedDriver::MoveAssembledParts(const std::string& name, const std::string* location) {
  // Depth-first from `name`; Assemble() refuses cycles, so this ends (depth <= #objects).
  const std::array<double, 3> at = objects_.at(name).position;
  for (auto& [other, o] : objects_) {
    if (o.assembled_into != name) continue;
    for (int k = 0; k < 3; ++k) o.position[k] = at[k] + o.offset[k];
    if (location) o.location = *location;
    MoveAssembledParts(other, location);
  }
}

SenseResult SimulatedDriver::Sense(const std::string& literal) {
  std::lock_guard lock(mutex_);
  if (facts_.contains(literal)) {
    if (!facts_[literal].is_boolean()) {
      return DriverFailure("hidden fact " + literal + " is not a boolean");
    }
    return Sensed{facts_[literal].get<bool>(), "hidden world: " + literal};
  }
  const auto open = literal.find('(');
  const auto close = literal.rfind(')');
  if (open != std::string::npos && close != std::string::npos && close > open) {
    const std::string pred = literal.substr(0, open);
    const std::string arg = literal.substr(open + 1, close - open - 1);
    if (sensors_.contains(pred) && sensors_[pred].contains("weight_above")) {
      if (!weights_.contains(arg) || !weights_[arg].is_number()) {
        return DriverFailure("hidden world has no weight for '" + arg + "'");
      }
      const double w = weights_[arg].get<double>();
      const double limit = sensors_[pred]["weight_above"].get<double>();
      return Sensed{w > limit,
                    "weight " + std::to_string(w) + " kg vs " + std::to_string(limit) + " kg"};
    }
  }
  return DriverFailure("no hidden answer for " + literal);
}

json SimulatedDriver::WorldJson() const {
  std::lock_guard lock(mutex_);
  json out = {{"objects", json::object()}, {"robots", json::object()}, {"regions", json::object()}};
  for (const auto& [name, o] : objects_) {
    out["objects"][name] = {{"position", o.position},
                            {"location", o.location},
                            {"held_by", o.held_by},
                            {"assembled_into", o.assembled_into}};
  }
  for (const auto& [name, r] : robots_) {
    out["robots"][name] = {{"joints", r.joints}, {"at", r.at}, {"holding", r.holding}};
  }
  for (const auto& [name, region] : regions_) {
    json inside = json::array();
    for (const auto& [oname, o] : objects_) {
      bool in = true;  // by position: a held object counts where the hand holds it
      for (int k = 0; k < 3; ++k) {
        in = in && o.position[k] >= region.min[k] && o.position[k] <= region.max[k];
      }
      if (in) inside.push_back(oname);
    }
    out["regions"][name] = inside;
  }
  return out;
}

}  // namespace kaboum::drivers
