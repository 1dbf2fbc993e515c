#pragma once
/// @file
/// The motions a World makes and checks: a robot's waypoints joined by joint interpolation,
/// what it holds on each segment, the stage of the action each segment belongs to; the
/// bounding swept volume of a motion; the queries of the transit, handover and bimanual
/// assembly motions.

#include <optional>
#include <string>
#include <vector>

#include "kaboum/common/expected.h"
#include "kaboum/geometry/swept_volume.h"
#include "kaboum/tamp/failure.h"
#include "kaboum/tamp/quantised_key.h"
#include "kaboum/tamp/scene.h"

namespace kaboum::tamp {

/// One held object during a motion: its type and pose in the tool frame.
struct Held {
  std::string object_type;
  Pose X_TO = Pose::Identity();
};

/// A motion of one robot: waypoints joined by joint interpolation. `held[i]` is what the
/// robot carries on segment i (waypoints i → i+1).
struct Motion {
  int robot = -1;
  std::vector<Eigen::VectorXd> waypoints;
  std::vector<std::optional<Held>> held;
  /// support[i]: on segment i the held object leaves or reaches its support surface, so it
  /// is not checked against static obstacles or objects there (it touches what it rests
  /// on; a support segment is one 2 cm step of a vertical lift or descent).
  std::vector<bool> support;
  /// stages[i]: the part of the action segment i belongs to (transit, pre-grasp, lift…),
  /// for failure reasons; may be shorter than `held` (the rest is kUnknown).
  std::vector<MotionStage> stages;
  bool empty() const { return waypoints.empty(); }
  MotionStage stage(std::size_t segment) const {
    return segment < stages.size() ? stages[segment] : MotionStage::kUnknown;
  }
};

/// A motion, or why it cannot be made (failure.h).
using MotionResult = Expected<Motion, MotionFailure>;

/// A bounding swept volume of a motion (geometry::ComputeSweptVolume per run of segments
/// holding the same object): all of its pieces (vs other robots) and subsets of them by
/// index: without the held object on support segments (vs objects), additionally without
/// the links rigid with the robot's root (vs statics), and the robot's links only.
/// Refers to the WorldModel's robot and object-type polytopes: valid while the model lives
/// (a World keeps its model alive).
struct SweptVolume {
  geometry::SweptVolume all;
  geometry::SweptSubset vs_objects;
  geometry::SweptSubset vs_statics;
  geometry::SweptSubset robot_only;  ///< the robot's links, no held object
};

/// An object standing still during a transit (PlanTransitMotion).
struct PlacedObject {
  std::string type;
  Pose X_WO = Pose::Identity();
};

/// Another robot standing still during a transit, and what it holds.
struct RobotAt {
  int robot = -1;
  Eigen::VectorXd q;
  std::optional<Held> held;
};

/// A transit of one robot between two configurations (the §6 state map's `move`).
struct TransitQuery {
  int robot = -1;
  Eigen::VectorXd q_start;
  Eigen::VectorXd q_goal;
  std::optional<Held> held;  ///< what the robot carries
  /// Parts assembled into the held object (each with its pose in the tool frame), swept
  /// and checked like it; needs `held`.
  std::vector<Held> carried;
  std::vector<PlacedObject> objects;  ///< obstacles besides the statics
  std::vector<RobotAt> others;        ///< other robots; a robot not listed stands at home
};

/// A handover: the giver presents the object at X_WO (`present`), the taker approaches and
/// grasps it there (`take`: its pick motion, ending at home holding it), the giver lets go
/// and retreats (`release`: the giver's approach at X_WO reversed).
struct HandoverMotions {
  Pose X_WO = Pose::Identity();
  Motion present, take, release;
};

/// A bimanual assembly: the holder presents the parent at the assembly site (`present`),
/// the inserter places the child at X_site · X_PC (`insert`, a place motion).
struct BimanualMotions {
  Pose X_site = Pose::Identity();
  Motion present, insert;
};

/// How a motion moves an object between two poses.
enum class TransferMode { kJoint, kUpright };

/// Appends what a robot holds (nothing, or the object type and X_TO) to a cache key.
void AddHeld(QuantisedKey& key, const std::optional<Held>& held);

}  // namespace kaboum::tamp
