#pragma once
/// @file
/// Why a motion could not be made, as data: the stage of the action that failed (the
/// grasp itself, the pre-grasp retreat, the lift, a transit, the placement, a handover…),
/// and what to change — for reach how far the pose lies beyond the robot's workspace or
/// which joint is at its limit, for a collision which robot link hit which body at which
/// waypoint. The World's motion primitives return it (`Expected<Motion, MotionFailure>`),
/// the action-semantics core and the planner's no-plan explanation pass it on unchanged,
/// and the daemon's status and the client print or serialise it (MotionFailureToJson).
///
/// A MotionFailure is an expected outcome (an unreachable grasp is a result, not an
/// error): nothing here throws except MotionFailureFromJson on malformed text.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kaboum/common/expected.h"
#include "kaboum/common/failure.h"

namespace kaboum::tamp {

/// The part of an action's motion that failed, in the order a pick-and-place runs them.
enum class MotionStage {
  kUnknown,
  kGrasp,     ///< IK of the tool at the grasp pose X_WO · X_OT
  kPreGrasp,  ///< the straight approach line grasp ↔ pre-grasp (GraspSpec::approach)
  kLift,      ///< the vertical line up by sampling.lift_height (after grasp, before place)
  kTransit,   ///< a joint-space move between home and a lifted pose, or a §6 `move`
  kPlace,     ///< IK of the tool at the placement pose, or the descent onto it
  kRetreat,   ///< the line back to the pre-grasp after releasing
  kTransfer,  ///< the move of a held object across, at lift height
  kPresent,   ///< presenting a held object (handover, bimanual assembly)
  kHandover,  ///< the handover as a whole (no pose where both arms succeed)
  kAssemble,  ///< an insertion into a parent object
  kHome,      ///< the robot's home configuration itself
};

/// One failure of a motion. Fields that do not apply are empty / -1 / unset.
struct MotionFailure {
  enum class Kind {
    kUnreachable,  ///< no IK solution: the pose is outside the workspace (see distance_m)
    kJointLimit,   ///< a solution needs a joint beyond its limit (see joint)
    kJointJump,    ///< a Cartesian line would switch IK branch (a joint jump)
    kCollision,    ///< the motion comes within ε of a body (see link, body, waypoint)
    kNoCandidate,  ///< no sampled candidate worked (handover poses, transit samples)
    kNotDefined,   ///< the scene defines no grasp / assembly / site for this action
  };
  MotionStage stage = MotionStage::kUnknown;
  Kind kind = Kind::kUnreachable;
  std::string robot;   ///< the robot's scene name
  std::string object;  ///< the object (or object type) being moved
  std::string link;    ///< collision: the robot link (or "held <type>") that hit
  std::string body;    ///< collision: what it hit, e.g. "static table", "object part2",
                       ///< "robot right link wrist_3_link"
  int waypoint = -1;   ///< collision: the index of the waypoint (segment start) in the motion
  /// Reach: how far (m) the unreachable tool position lies beyond the robot's workspace
  /// (its distance from the base minus the arm's reach); unset when not computed.
  std::optional<double> distance_m;
  std::string joint;    ///< joint limit: the joint at its limit
  std::string message;  ///< one line saying what failed and what to change
};

/// "grasp", "pre-grasp", "lift", "transit", "place", "retreat", "transfer", "present",
/// "handover", "assemble", "home", "unknown".
std::string_view ToString(MotionStage stage);
/// The inverse of ToString(MotionStage); for any other text a Failure of kind
/// "unknown_stage" whose message names the text and the stages there are.
Expected<MotionStage, Failure> ParseMotionStage(std::string_view text);
/// "unreachable", "joint_limit", "joint_jump", "collision", "no_candidate", "not_defined".
std::string_view ToString(MotionFailure::Kind kind);
/// The inverse of ToString(MotionFailure::Kind); for any other text a Failure of kind
/// "unknown_kind" whose message names the text and the kinds there are.
Expected<MotionFailure::Kind, Failure> ParseMotionFailureKind(std::string_view text);

/// One line: "<stage>: <message>" followed by the fields that are set, e.g.
/// "lift: robot ur5 cannot lift part1 … (0.042 m beyond the workspace)".
std::string Describe(const MotionFailure& failure);

/// A JSON object {"stage", "kind", "robot", "object", "link", "body", "waypoint",
/// "distance_m", "joint", "message"} (fields that do not apply are left out; stage, kind
/// and message always present).
std::string MotionFailureToJson(const MotionFailure& failure);
/// The inverse of MotionFailureToJson. Throws kaboum::ParseError for text that is not
/// such an object (unknown stage or kind, wrong types).
MotionFailure MotionFailureFromJson(std::string_view json_text);

bool operator==(const MotionFailure& a, const MotionFailure& b);

}  // namespace kaboum::tamp
