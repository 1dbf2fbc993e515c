#pragma once
/// @file
/// Motion generation over a World: grasp reachability (geometry's IK), pick / place /
/// upright-transfer motions (joint interpolation through waypoints, Cartesian lines with a
/// fixed tool orientation from geometry/path.h), handovers, assemblies, and transits.
/// Every IK answer and sampled transit is memoised in the World's WorldCache.
///
/// Transit segments (home ↔ above a grasp or place) are joint interpolation, or with the
/// scene's sampling.transit "sampling" PlanTransit paths (transit.h) around the statics
/// when the direct one collides; PlanTransitMotion plans one among explicit object poses
/// and robot configurations (the §6 state map's `move`).
/// Collisions are not checked by the motion builders but where said (motion_check.h).

#include <string>

#include "kaboum/tamp/motion.h"
#include "kaboum/tamp/transit.h"

namespace kaboum::tamp {

class World;

/// The pick motion of robot `r` for an object of `type` at X_WO: home → pre-grasp → grasp
/// (free), then grasp → lifted → home (holding it). When no grasp of the type works, the
/// failure of the grasp that got furthest: stage kGrasp (no IK at the grasp pose),
/// kPreGrasp (the approach line) or kLift (the line up by sampling.lift_height), with the
/// distance of the unreachable pose beyond the workspace (position-only IK residual) or
/// the joint at its limit; kNotDefined when the robot has no grasp of the type.
MotionResult PickMotion(const World& world, int r, const std::string& type, const Pose& X_WO);
/// The approach only: home → pre-grasp → grasp (free); the robot ends at the grasp.
MotionResult GraspMotion(const World& world, int r, const std::string& type, const Pose& X_WO);
/// The place motion: home → above → placed (holding), then → pre-grasp retreat → home.
/// Failures as PickMotion's, with kPlace for the IK at the placement pose and kRetreat
/// for the line back to the pre-grasp.
MotionResult PlaceMotion(const World& world, int r, const std::string& type, const Pose& X_WO);
/// Starts at the grasp of X_from (the end of GraspMotion) and moves the object to X_to,
/// releases it and returns home: kJoint interpolates joints through the lifted poses;
/// kUpright follows Cartesian straight lines with the tool orientation fixed (so the
/// object stays upright), sampled densely and checked for joint continuity.
/// Failures: the grasp's (as PickMotion), kTransfer (IK above X_to, or the Cartesian line
/// across), kPlace (the descent), kRetreat.
MotionResult TransferMotion(const World& world, int r, const std::string& type, const Pose& X_from,
                            const Pose& X_to, TransferMode mode);
/// Presents an object of `type` at X_WO: home → above (lift height) → X_WO, holding it
/// throughout (a handover or a held assembly part); the robot ends at the grasp.
MotionResult PresentMotion(const World& world, int r, const std::string& type, const Pose& X_WO);

/// A handover of an object of `type` from robot `giver` to robot `taker` (different):
/// candidate poses are the object upright at the midpoint of the two bases, raised by
/// sampling.handover_height, at sampling.handover_samples yaws; the first whose motions
/// exist, are clear of the environment, and are clear of the other robot standing at
/// its handover configuration wins. If none: stage kHandover, kind kNoCandidate, the
/// message giving the last candidate's reason. Objects are not checked (callers check
/// them against their world state).
Expected<HandoverMotions, MotionFailure> PlanHandover(const World& world, int giver,
                                                      const std::string& type, int taker);
/// The bimanual assembly of `child_type` into `parent_type` (scene assembly with a
/// `site`): motions exist, are clear of the environment, and the insertion is clear of
/// the holder and the parent it holds (the held child may touch the parent). Otherwise
/// the failing motion's reason (kNotDefined if the scene has no such assembly or site).
Expected<BimanualMotions, MotionFailure> PlanBimanualAssembly(const World& world, int holder,
                                                              const std::string& parent_type,
                                                              int inserter,
                                                              const std::string& child_type);
/// Single-arm assembly: robot r places the held child at X_parent · X_PC; the motion is
/// clear of the environment and its robot links clear of the parent. Otherwise why not
/// (stage kAssemble for a collision with the parent).
MotionResult AssembleMotion(const World& world, int r, const std::string& child_type,
                            const std::string& parent_type, const Pose& X_parent);

/// A collision-free transit motion for the §6 `move` action: robot query.robot from
/// q_start to q_goal among the statics, query.objects and the other robots at their
/// listed configurations (unlisted ones at home), holding query.held. The direct joint
/// interpolation when its bounding swept volume (carried parts included) is free, else
/// PlanTransit (options: the scene's — WorldModel::transit_options() — or `options`,
/// seeded from their seed and the query, so the answer does not depend on call order).
/// The motion's segments all carry query.held, none is a support segment. Cached by every
/// argument. Throws InvalidArgument for a bad robot index, an unknown object type, carried
/// parts without a held object, or configurations of the wrong size.
Expected<Motion, TransitFailure> PlanTransitMotion(const World& world, const TransitQuery& query);
Expected<Motion, TransitFailure> PlanTransitMotion(const World& world, const TransitQuery& query,
                                                   const TransitOptions& options);

}  // namespace kaboum::tamp
