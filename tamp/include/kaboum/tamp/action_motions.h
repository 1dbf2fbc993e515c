#pragma once
/// @file
/// The action-semantics core: what one bound action (a scene "actions" binding, scene.h
/// ActionBindingSpec) means geometrically. Given the World, a geometric state, the binding
/// and the action's arguments, ActionMotions says which robot performs it, the certified
/// motions it runs (with how the executor runs them and what each was checked against) and
/// the state after it — or why it cannot be done. Everything that follows a plan of a bound
/// domain through the geometry asks it: the offline replay (ReplayPlan, scenario.h), the
/// daemon's driver parts (MotionsForPlan, driver_parts.h) and the generic externs'
/// robot choice (externs.h, through ClearPrimitiveMotion), so they cannot disagree.
///
/// The semantics of each binding (robots chosen as the externs choose them: the binding's
/// robot argument, else the robot holding the object, else the first robot whose motion
/// exists and is clear of the environment — statics and the other robots at home):
///
/// | motion | needs | motions | after |
/// |---|---|---|---|
/// | pick | the object in the scene | PickMotion from its pose, ends home | held by the robot |
/// | grasp | the object in the scene | GraspMotion, ends at the grasp | held by the robot |
/// | place | the robot holds the object | PlaceMotion at the location, ends home | at the location
/// | | transfer, transfer_upright | — | TransferMotion from its pose to the location | where the
/// tool lets go of it | | return | the robot holds it | PlaceMotion at its initial pose | at its
/// initial pose | | assemble | the robot holds it | AssembleMotion into the parent where it rests |
/// assembled into the parent | | assemble_bimanual | robot holds the parent, robot2 the object |
/// present, insert, present reversed | parent at the site (still held), object assembled into it |
/// | handover | robot holds the object | present, robot2's approach (then it grips), robot's
/// release, robot2's lift | held by robot2 |
///
/// A "drop" binding's object leaves the scene after its motion. Binding actions start and
/// end with every robot at home (a grasp ends at the grasp, and the transfer that follows
/// starts there), so they leave `q` at home, and a held object's X_WO stays the pose it was
/// gripped at (the World's motions are built from it).
///
/// Thread safety: as the World (safe); results are values.

#include <Eigen/Core>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "kaboum/common/expected.h"
#include "kaboum/tamp/failure.h"
#include "kaboum/tamp/world.h"
#include "kaboum/tamp/world_state.h"

namespace kaboum::tamp {

/// A place the executor knows by name: a scene location, "<robot>@home" (the tool at
/// home), "<object>@start" (an object placed by pose), or a pose the action creates
/// ("<object>@handover", "<child>@<parent>", "<object>@removed" where a drop lets go of
/// it), which comes with `at` (world frame, m).
struct NamedPlace {
  std::string name;
  std::optional<Eigen::Vector3d> at;
};

/// One certified motion of an action: the waypoints the World built and checked, how the
/// executor runs it, and what the exact replay checks it against.
struct ActionMotion {
  Motion motion;
  int object = -1;  ///< the object it grips, carries or lets go of (scene index), -1: none
  /// Where a release inside the motion leaves `object`; an empty name: where it lies.
  NamedPlace release;
  /// Where the robot is when the motion ends; an empty name: where `object` lies (a grasp).
  NamedPlace end;
  bool drop = false;        ///< the motion ends by letting go of `object`, which leaves the scene
  bool grip_after = false;  ///< after the motion the robot grips `object` (a handover's taker)
  int assemble_into = -1;   ///< the release inserts `object` into this object (scene index)
  Eigen::Vector3d assembled_offset =
      Eigen::Vector3d::Zero();  ///< object minus parent position (W, m)
  /// The replay's checks, besides the statics and the other robots at home: every object
  /// of the state except these (and whatever is assembled with them, held or removed).
  std::vector<int> skip;
  int links_clear_of = -1;          ///< an object checked against the robot's links only
  std::optional<RobotAt> robot_at;  ///< another robot as it stands during this motion
  /// false: the motion retraces an earlier one of the same action (the same certified
  /// waypoints backwards), which the replay does not check again.
  bool replayed = true;
};

/// What a bound action does.
struct ActionOutcome {
  int robot = -1;                     ///< the robot chosen (the first one of a two-robot action)
  std::vector<ActionMotion> motions;  ///< in execution order
  GeometricState after;               ///< the state after the action
  /// Waypoints of the World's motions the action runs (the paper's "waypoints" column).
  std::size_t waypoints = 0;
};

/// Why a bound action cannot be done in a state.
struct ActionFailure {
  MotionStage stage = MotionStage::kUnknown;
  std::string robot;   ///< the robot's scene name, when one was chosen or named
  std::string object;  ///< the object's scene name
  std::string what;    ///< one line, e.g. "places bottle2 which the robot does not hold"
  /// When a motion primitive of the World failed: its reason (stage, link, body, waypoint,
  /// distance), unchanged; none when the action's preconditions on the state do not hold.
  std::optional<MotionFailure> why;
};

/// The meaning of `binding` applied to `args` in `state` (see the file comment). A binding
/// with motion kNone has no motions and leaves the state as it is. Returns an ActionFailure
/// when the action cannot be done in that state; throws InvalidArgument if the binding
/// names an argument index the action does not have.
Expected<ActionOutcome, ActionFailure> ActionMotions(const World& world,
                                                     const GeometricState& state,
                                                     const ActionBindingSpec& binding,
                                                     std::span<const std::string> args);

/// The stage a binding's failure is reported under when no motion primitive says more (an
/// argument that is not in the scene, an object the robot does not hold): pick and grasp
/// kGrasp, place and return kPlace, transfers kTransfer, assemblies kAssemble, handover
/// kHandover; kUnknown only for kNone, which cannot fail.
MotionStage StageOf(ActionBindingSpec::Motion motion);

/// The World's motion of a one-robot primitive (pick, grasp, place, transfer,
/// transfer_upright) for robot r and an object of `type` at X_WO (to X_to for place and
/// transfers), or why there is none; not checked against the environment.
MotionResult PrimitiveMotion(const World& world, ActionBindingSpec::Motion primitive, int r,
                             const std::string& type, const Pose& X_WO,
                             const std::optional<Pose>& X_to = std::nullopt);

/// PrimitiveMotion if it exists and is clear of the environment (statics, other robots at
/// home): the robot choice of every binding and of the generic externs. Otherwise
/// PrimitiveMotion's failure, or for a motion that collides a kCollision failure without
/// the costly explanation (CollisionFailure gives it; with `collided`, the motion is moved
/// there for it).
MotionResult ClearPrimitiveMotion(const World& world, ActionBindingSpec::Motion primitive, int r,
                                  const std::string& type, const Pose& X_WO,
                                  const std::optional<Pose>& X_to = std::nullopt,
                                  std::optional<Motion>* collided = nullptr);

/// Checks one motion of an action densely against the exact meshes (FCL, no ε) in
/// `before` (the state the action started in): statics and the other robots at home,
/// the objects it does not skip, `links_clear_of` and `robot_at`. Returns "" or what it
/// hits, as a sentence ("the motion collides with object o3 (exact replay)").
std::string ExactActionMotionHit(const World& world, const GeometricState& before,
                                 const ActionMotion& motion);

}  // namespace kaboum::tamp
