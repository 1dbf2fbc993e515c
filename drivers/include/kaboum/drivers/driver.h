#pragma once
/// @file
/// The one interface through which kaboum-exec commands robots: start/stop, read state,
/// execute a time-parameterised joint trajectory, open/close a gripper, and answer sensing
/// queries. A real robot driver and the SimulatedDriver implement it; the PlanFollower
/// (plan_follower.h) only sees this interface.
///
/// Threading: a driver is used by one executor thread at a time; `should_stop` callbacks are
/// polled at the control rate so the caller can abort a motion (cancel, daemon lost).

#include <array>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/common/expected.h"
#include "kaboum/common/failure.h"
#include "kaboum/drivers/trajectory.h"

namespace kaboum::drivers {

/// The observable state of the robots and (for simulators) the world.
struct DriverState {
  std::map<std::string, std::vector<double>> joints;     ///< robot -> joint positions
  std::map<std::string, std::string> holding;            ///< robot -> held object ("" = none)
  std::map<std::string, std::array<double, 3>> objects;  ///< object -> position in W (m)
};

/// Outcome of a driver command: Done (kaboum/common/expected.h), or a Failure of kind "driver" with
/// a message (not an exception: a robot refusing a motion is an expected outcome).
using DriverResult = Expected<Done, Failure>;
/// The failure side of a DriverResult or SenseResult: `return DriverFailure("...")`.
inline Unexpected<Failure> DriverFailure(std::string message) {
  return MakeFailure("driver", std::move(message));
}

/// A sensing query's answer.
struct Sensed {
  bool value = false;   ///< the sensed truth value
  std::string message;  ///< how it was sensed, e.g. "weight 0.02 kg vs 0.10 kg"
};
/// Outcome of a sensing query: the answer, or why the sensor could not answer.
using SenseResult = Expected<Sensed, Failure>;

/// Called during a motion with progress in [0, 1].
using ProgressFn = std::function<void(double)>;
/// Polled at the control rate; returning true aborts the motion (the robot stops).
using StopFn = std::function<bool()>;

class Driver {
 public:
  virtual ~Driver() = default;
  /// Powers up / connects. Returns a failure if the robot is not ready.
  virtual DriverResult Start() = 0;
  /// Announces the plan step about to run ("pickUp(b0,left,loc0)"); a driver may refuse it
  /// (robot in fault, step known to fail in a simulation). Default: accept.
  virtual DriverResult BeginStep(const std::string& /*label*/) { return Done{}; }
  /// Brings every robot to a safe stop. Idempotent; safe to call from a fault path.
  virtual void Stop() = 0;
  virtual DriverState ReadState() const = 0;
  /// Moves `robot` along `trajectory` (its joint count must match the robot). `target` names
  /// the symbolic location reached at the end ("" if none), for simulators that track poses.
  virtual DriverResult ExecuteTrajectory(const std::string& robot,
                                         const QuinticTrajectory& trajectory,
                                         const std::string& target, const ProgressFn& progress,
                                         const StopFn& should_stop) = 0;
  /// Closes the gripper of `robot` on `object` (grasp) or opens it (release).
  virtual DriverResult Gripper(const std::string& robot, bool close, const std::string& object) = 0;
  /// Answers the sensing query `literal` (e.g. "isEmpty(bottle0)").
  virtual SenseResult Sense(const std::string& literal) = 0;
  /// The joint configuration of `robot` at symbolic location `location`, if the driver
  /// knows one (a simulator's world; a real cell's taught poses). Default: none.
  virtual std::optional<std::vector<double>> ConfigAt(const std::string& /*robot*/,
                                                      const std::string& /*location*/) const {
    return std::nullopt;
  }
  /// Names a location at `position` (metres, world frame) for later `target`s (a daemon
  /// part's release or handover pose, plan_follower.h "at"); redefining a name moves it.
  /// Default: ignored (a real cell tracks no symbolic locations).
  virtual void DefineLocation(const std::string& /*name*/,
                              const std::array<double, 3>& /*position*/) {}
  /// Records that `object`, just released, is assembled into `parent` with its position at
  /// `p_PO_W` from the parent's (metres, world frame): a simulator moves it with `parent`
  /// from then on, transitively (a real cell's parts move by themselves). Default: accepted
  /// and ignored.
  virtual DriverResult Assemble(const std::string& /*object*/, const std::string& /*parent*/,
                                const std::array<double, 3>& /*p_PO_W*/) {
    return Done{};
  }
  /// Joint limits of `robot` (for trajectory planning). Throws InvalidArgument if unknown.
  virtual JointLimits Limits(const std::string& robot) const = 0;
  /// The world after a run, as the daemon checks the task's goal in it (the executor's
  /// "__end__" step): {"objects": {name: {"location", "held_by", ...}}, "robots": {...},
  /// "regions": {...}} as SimulatedDriver::WorldJson. Default: an empty object (a cell that
  /// reports no world; the daemon then verifies only goals that need none).
  virtual nlohmann::json WorldJson() const { return nlohmann::json::object(); }
};

}  // namespace kaboum::drivers
