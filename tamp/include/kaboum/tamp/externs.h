#pragma once
/// @file
/// The generic robotics extern library: procedures bound by name for any domain, answered
/// by a World (one scene). Arguments are planner object names and are resolved against the
/// scene: robots, objects (initial pose), named locations and regions. Every procedure
/// depends only on its arguments, so domains may call them as `extern*` (memoised by the
/// planner); the World caches IK, motions, swept volumes and predicate results below that.
///
/// | name | arguments | true when |
/// |---|---|---|
/// | isReachable | (location, robot) in any order | the robot can pick and place some grasped
/// object type at the location (IK, motions clear of statics and other robots) | | isReachable |
/// (object, robot) | the robot can pick the object at its initial pose | | isReachable | (robot,
/// object, location) | pick and place of that object at that location | | graspMotionCollides |
/// (object o, object p) | the pick motion of o (initial pose, first robot able to pick it) sweeps
/// into p; (o, o) is true iff no robot can pick o | | graspMotionCollides | (location l, robot r,
/// object o, object p, location lp) | r picking o at l sweeps into p standing at lp (false if p =
/// o; true if r cannot pick o at l) | | placeMotionCollides | (location l, robot r, object o,
/// object p, location lp) | r placing o at l sweeps into p standing at lp | | includes | (region,
/// location) | every object type some robot grasps, placed at the location, lies in the ε-trimmed
/// region | | includes | (region, object, location) | that object placed at the location lies in
/// the ε-trimmed region | | canTransfer / canTransferUpright | (object, location) | the first robot
/// able to grasp the object can carry it to the location (joint interpolation / Cartesian lines
/// with the tool orientation fixed), clear of the environment | | transferCollides /
/// transferUprightCollides | (object o, location l, object p) | that transfer of o to l sweeps into
/// p at its initial pose (false if p = o) | | transferCollidesAt / transferUprightCollidesAt |
/// (object o, location l, object p, location lp) | that transfer sweeps into p standing at lp | |
/// canAssemble | (robot r, object c, object p) | r, holding c, can insert it into p at p's initial
/// pose (scene `assemblies`: X_PC of c's type in p's type): place motion clear of the environment
/// and other objects, r's links clear of p | | canAssembleBimanual | (robot h, object p, robot r,
/// object c) | h presents p at the assembly's `site` and r inserts c into it there: motions clear
/// of the environment and other objects, r's motion clear of h and p | | canHandover | (robot g,
/// object o, robot t) | g can present o at a generated handover pose (midpoint of the bases, raised
/// by `sampling.handover_height`, sampled yaw) where t can grasp it, each arm clear of the other |
///
/// The language has no overloading, so a domain declares each name with one of its
/// arities.
///
/// An argument that names nothing of the scene throws kaboum::InvalidArgument naming the
/// procedure, the argument and what was expected. Thread safety: as World (safe).

#include <memory>
#include <string>
#include <vector>

#include "kaboum/planner/externs.h"
#include "kaboum/tamp/state_map.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {

/// The names RegisterGenericExterns binds (the table above, then StateExternNames()).
const std::vector<std::string>& GenericExternNames();

/// Binds every generic extern on `registry`, answered by `world` (shared, kept alive),
/// including the stateful externs of state_map.h, which it returns (for ReplayStatePlan and
/// the "geometric states" count). Every registration on the same World shares one StateMap
/// that lives as long as the World, so registries sharing an extern* cache agree on the
/// symbols; a cache persisted by an earlier process holds symbols a new map never issued
/// (do not persist the stateful externs' entries).
/// With `context`, the geometry the externs ask is counted into it as well (one request's
/// counters, QueryContext), and every answer that says a motion cannot be made records why
/// in its failure record (QueryContext::failures): the stage, robot, object, and the link,
/// body and waypoint of a collision or the distance beyond the workspace or the joint at
/// its limit (failure.h). An answer the extern* cache gives that may mean such a failure
/// (isReachable, can* false; *Collides true) is noted for ResolveExternFailures. `context`
/// must outlive the registry's use.
std::shared_ptr<StateMap> RegisterGenericExterns(planner::ExternRegistry& registry,
                                                 std::shared_ptr<const World> world,
                                                 QueryContext* context = nullptr);

/// Asks the externs again for every call `context`'s failure record noted unresolved (an
/// answer from the extern* cache), recording what they find: afterwards the record is what
/// the request's calls found, as if each had run in it. Adds the geometry it asks to
/// `context`'s counters.
void ResolveExternFailures(const World& world, QueryContext& context);

}  // namespace kaboum::tamp
