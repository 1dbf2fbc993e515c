#pragma once
/// @file
/// A simulated robot cell: tracks joint states and object positions (a grasped object moves
/// with the hand), and answers sensing from a hidden world the planner does not know.
/// Gripping an object another robot holds is a handover when both robots are at the same
/// location (the giver's hand is empty after it); anywhere else it fails. An object
/// assembled into another (Assemble) keeps its offset from that parent in the world frame
/// whenever the parent moves (held, released, or carried inside a held part, to any depth);
/// it cannot be gripped. Positions only: the simulation tracks no orientations, so the
/// offset does not turn with the parent (exact for the scenarios' upright, coaxial parts).
///
/// World JSON (the "world" section of a scene, sent by the daemon in the root PlanBranch):
///   {"robots": {"left": {"joints": [0,..], "max_velocity": [..], "max_acceleration": [..],
///                        "configs": {"loc0": [..], ...}}},
///    "locations": {"loc0": [x, y, z], ...},             // metres, world frame W
///    "objects": {"bottle0": "loc0", ...},               // initial location of each object
///    "regions": {"dishwasher": {"min": [x,y,z], "max": [x,y,z]}},
///    "sensors": {"isSpillable": {"weight_above": 0.1}}} // derived sensing rules
/// Hidden world JSON (a file given to kaboum-exec):
///   {"facts": {"isEmpty(bottle0)": true, ...},          // direct answers to sensing
///    "weights": {"bottle0": 0.02, ...},                 // kg, for "weight_above" sensors
///    "fail": ["pickUp(bottle1,left,loc1)"],             // steps whose motion fails
///    "fail_once": ["putDown(bottle1,left,loc1)"],       // steps that fail the first time only
///    "slip": ["bottle2"],                               // objects the gripper loses: closing
///                                                       // on one succeeds but it stays where
///                                                       // it lies, the opening later too
///    "lose_motion": ["putDown"]}                        // kaboum-exec strips the motion parts
///                                                       // of these actions' steps (a test of
///                                                       // the follower's refusal)

#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <set>

#include "kaboum/drivers/driver.h"

namespace kaboum::drivers {

/// Options of the simulation.
struct SimulatedDriverOptions {
  /// Simulated seconds per wall-clock second; 0 = run motions instantly (tests). Default 1.
  double time_scale = 1.0;
  /// Control (state update) rate in Hz, > 0. Default 100.
  double control_rate_hz = 100.0;
};

class SimulatedDriver final : public Driver {
 public:
  /// Throws InvalidArgument / ParseError-like InvalidArgument on a malformed world or hidden
  /// world (the message names the bad key and what was expected).
  SimulatedDriver(const nlohmann::json& world, const nlohmann::json& hidden,
                  SimulatedDriverOptions options = {});

  DriverResult Start() override;
  DriverResult BeginStep(const std::string& label) override;
  void Stop() override;
  DriverState ReadState() const override;
  DriverResult ExecuteTrajectory(const std::string& robot, const QuinticTrajectory& trajectory,
                                 const std::string& target, const ProgressFn& progress,
                                 const StopFn& should_stop) override;
  DriverResult Gripper(const std::string& robot, bool close, const std::string& object) override;
  SenseResult Sense(const std::string& literal) override;
  JointLimits Limits(const std::string& robot) const override;
  void DefineLocation(const std::string& name, const std::array<double, 3>& position) override;
  /// Fails (no change) for an unknown object or parent, an object held or already
  /// assembled, the object itself or one of its own parts as the parent, or a non-finite
  /// offset.
  DriverResult Assemble(const std::string& object, const std::string& parent,
                        const std::array<double, 3>& p_PO_W) override;

  /// The joint configuration of `robot` at symbolic location `location`, if the world
  /// defines one.
  std::optional<std::vector<double>> ConfigAt(const std::string& robot,
                                              const std::string& location) const override;
  /// The world as JSON: {"objects": {name: {"position": [..], "location": "..",
  /// "held_by": "..", "assembled_into": ".."}}, "robots": {name: {"joints": [..], "at": ".."}},
  /// "regions": {name: [objects whose position is inside, held or not]}}.
  nlohmann::json WorldJson() const override;
  /// Steps marked to fail (always) in the hidden world.
  const std::set<std::string>& failing_steps() const { return fail_; }

 private:
  struct Robot {
    std::vector<double> joints;
    JointLimits limits;
    std::map<std::string, std::vector<double>> configs;
    std::string at;
    std::string holding;
    std::string slipped;  // gripped but slipped out (hidden world "slip")
  };
  struct Object {
    std::array<double, 3> position{};
    std::string location;
    std::string held_by;
    std::string assembled_into;      // "" = none
    std::array<double, 3> offset{};  // position - the parent's, world frame
  };
  struct Region {
    std::array<double, 3> min{}, max{};
  };

  SimulatedDriverOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, Robot> robots_;
  std::map<std::string, std::array<double, 3>> locations_;
  std::map<std::string, Object> objects_;
  std::map<std::string, Region> regions_;
  nlohmann::json sensors_;
  nlohmann::json facts_;
  nlohmann::json weights_;
  std::set<std::string> fail_;
  std::set<std::string> fail_once_;  // erased when they failed
  std::set<std::string> slip_;
  bool started_ = false;

  Robot& RobotOrThrow(const std::string& name);
  // Puts every part assembled into `name` (transitively) at its offset from its parent;
  // `location` (if not null) becomes their location. Caller holds mutex_.
  void MoveAssembledParts(const std::string& name, const std::string* location);
};

}  // namespace kaboum::drivers
