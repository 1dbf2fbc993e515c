#pragma once
/// @file
/// Motion checking over a World: a motion's bounding swept volume (geometry's
/// ComputeSweptVolume, paper Eq. 2–4), bounded collision predicates on it (geometry's GJK
/// and broad phase), the exact variant and dense replay (geometry's FCL baseline,
/// exact_baseline.h, on the original triangles), collision explanations, and ε-trimmed
/// region inclusion. Swept volumes and predicate answers are memoised in the World's
/// WorldCache (keyed by the motion's waypoints, held objects and support flags, and what
/// it is checked against).
///
/// A check takes a MotionCheckRequest (what to check against, and how) and answers a
/// MotionCheckResult; MotionCollides is the answer's `collides`.

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/tamp/motion.h"

namespace kaboum::tamp {

class World;

/// What a motion is checked against, and how.
struct MotionCheckRequest {
  enum class Target {
    kObject,       ///< an object of `object_type` at X_WO
    kEnvironment,  ///< the statics and the other robots at home
    kStatics,      ///< the static obstacles only
    kRobotAt,      ///< robot `other` standing at q_other, holding `held_other`
  };
  enum class Method {
    /// Bounded (GJK on swept volumes, within ε) or exact per the World's
    /// WorldOptions::exact_predicates; cached.
    kWorld,
    /// Exact dense replay (FCL on the original triangles, no ε), whatever the options;
    /// not cached.
    kExact,
  };
  Target target = Target::kEnvironment;
  Method method = Method::kWorld;
  /// kObject: the object. `held_too` false checks only the robot's links (the held object
  /// is meant to touch this one: an assembly mate).
  std::string object_type;
  Pose X_WO = Pose::Identity();
  bool held_too = true;
  /// kRobotAt: the other robot, where it stands and what it holds (checked against the
  /// moving robot's links only: the two held objects are assembly mates or a handed-over
  /// object).
  int other = -1;
  Eigen::VectorXd q_other;
  std::optional<Held> held_other;

  static MotionCheckRequest Object(std::string type, const Pose& X_WO);
  /// Against the object of `type` at X_WO with the robot's links only.
  static MotionCheckRequest ObjectLinks(std::string type, const Pose& X_WO);
  static MotionCheckRequest Environment();
  static MotionCheckRequest Statics();
  static MotionCheckRequest RobotAt(int other, Eigen::VectorXd q_other,
                                    std::optional<Held> held_other);
  /// This request by exact dense replay.
  MotionCheckRequest Exact() const;
};

/// The answer of a check.
struct MotionCheckResult {
  /// Bounded: the motion's sweep comes within ε of the target; exact: it touches it.
  bool collides = false;
  /// The answer was found in the World's cache.
  bool cached = false;
};

/// Checks motion `m` of robot m.robot as `request` says.
MotionCheckResult CheckMotion(const World& world, const Motion& m,
                              const MotionCheckRequest& request);
/// CheckMotion(world, m, request).collides.
bool MotionCollides(const World& world, const Motion& m, const MotionCheckRequest& request);

/// The bounding swept volume of `m` (cached by the motion's waypoints).
std::shared_ptr<const SweptVolume> Sweep(const World& world, const Motion& m);
/// Checks a given sweep of `m` (bounded, not cached): targets kObject and kEnvironment.
MotionCheckResult CheckSweep(const World& world, const Motion& m, const SweptVolume& sweep,
                             const MotionCheckRequest& request);

/// Why `m` collides, for a motion a check reported colliding: the first waypoint (segment
/// start) at which a robot link (or the held object, link "held <type>") hits a static
/// obstacle ("static <name>"), another robot at home ("robot <name> link <link>") or one of
/// `objects` ("object <name>"), by exact dense replay; when only the bounded model collides
/// (within ε), the first bounded piece that does. Stage from m.stages, kind kCollision.
/// When nothing is found, a kCollision failure saying `what` collides. Slow (explanations
/// only).
MotionFailure CollisionFailure(
    const World& world, const Motion& m, const std::string& what,
    const std::vector<std::pair<std::string, PlacedObject>>& objects = {});
/// CollisionFailure's search alone: the failure found, or (nothing found, the motion is
/// free to the exact and the bounded model) an Unexpected saying so.
Expected<MotionFailure, std::string> ExplainCollision(
    const World& world, const Motion& m,
    const std::vector<std::pair<std::string, PlacedObject>>& objects = {});

/// ε-trimmed inclusion of an object of `type` at X_WO in `region` (never a false
/// "inside").
bool Includes(const World& world, const RegionSpec& region, const std::string& type,
              const Pose& X_WO);

}  // namespace kaboum::tamp
