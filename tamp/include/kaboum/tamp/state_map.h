#pragma once
/// @file
/// The symbolic–geometric state map (paper §6) and the stateful generic externs.
///
/// A GeometricState is everything the geometry of a scene can change: every robot's joint
/// configuration, every object's world pose, which robot holds which object (and how: the
/// object's pose in the tool frame) and which object is assembled into which. A StateMap
/// gives each distinct state one symbol: "g0" is the scene's initial state (robots at home,
/// objects at their scene poses), later states get "g1", "g2", ... in the order they are
/// first interned. Two states are the same when their canonical keys (QuantisedKey,
/// quantised_key.h: joint values, positions and rotation entries as integers at 1e-9 rad /
/// m, -0 = +0) are equal, plus the attachment and assembly relations. The order is deterministic
/// for a given sequence of Intern() calls, hence for a given (single-threaded, deterministic)
/// search; it is not the paper's lexicographic order, which needs every state up front.
///
/// The stateful externs take a state symbol first and return the successor's symbol, or
/// "none" when the action is geometrically impossible in that state. Each builds the action's
/// motions with the World's primitives started at the robot's configuration IN THAT STATE
/// (the first segment is a joint-interpolated transit from there) and checks every motion's
/// bounding swept volume (robot and held object, plus any part
/// assembled into the held object) against the statics, the other robots at their
/// configurations in that state (and what they hold), and every object at its pose in that
/// state. The result depends only on the arguments (symbols never change meaning), so
/// domains call them as `extern*`; the World caches IK, motions, sweeps and predicate
/// results below that, and the StateMap keeps each transition's motions for the replay.
///
/// | name | arguments | successor |
/// |---|---|---|
/// | pick | (g, robot r, object o) | r (holding nothing) picks o at its pose in g: pick motion from
/// r's configuration, ends at home holding o | | place | (g, robot r, object o, sample k) | r
/// places the held o at the k-th sampled pose of the placement region (seeded by r, o, k), returns
/// home | | move | (g, robot r, sample k) | r moves (joint interpolation, holding what it holds;
/// with sampling.transit "sampling" a World::PlanTransitMotion path around the statics, objects and
/// other robots as g has them) to the k-th sampled configuration (home perturbed per joint, seeded
/// by r, k) | | handover | (g, robot giver, object o, robot taker) | giver presents o at a handover
/// pose (World::PlanHandover), taker approaches and grasps, giver releases and retreats home, taker
/// lifts home | | assemble | (g, robot r, object c, object p) | r inserts the held c into p at p's
/// pose in g (scene assembly X_PC), releases it, returns home | | assembleBimanual | (g, robot h,
/// object p, robot r, object c) | h presents the held p at the assembly site, r inserts the held c
/// into it there; h stays at the site holding p |
///
/// Objects an action grasps or releases (its target) are not checked against the motion that
/// grasps or releases them; the parts already assembled into the parent of an insertion are
/// its mates: only the robot's links are checked against them (the inserted part is meant
/// to touch them). Placements keep the object's z axis vertical. Objects are taken as
/// rotationally symmetric about their z axis: each motion uses the grasp yaw the World chose
/// for it and the held object follows the tool; where a motion was planned to put the object
/// at a pose and the tool reaches it within the IK tolerance, the state records that pose.
///
/// Thread safety: StateMap is safe from several threads (one mutex); the externs are as
/// safe as the World.

#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "kaboum/planner/externs.h"
#include "kaboum/planner/planner.h"
#include "kaboum/tamp/quantised_key.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/world.h"
#include "kaboum/tamp/world_state.h"

namespace kaboum::tamp {

/// One motion of a transition with what the externs checked it against: `during` is the
/// state it runs in (the robot starts at during.q[motion.robot]); `target` is the object it
/// grasps or releases (-1 for none), `mates` the objects only its robot links are checked
/// against, `carried` the parts assembled into its held object (each checked as held too).
struct StateStep {
  Motion motion;
  GeometricState during;
  int target = -1;
  std::vector<int> mates;
  std::vector<int> carried;
};

/// The motions of one transition between two state symbols.
struct StateTransition {
  std::string from, to;
  std::string call;  ///< e.g. "pick(g0, robot1, o2)"
  std::vector<StateStep> steps;
};

/// Counters of a StateMap (the paper's "geometric states" column is states()).
struct StateMapStats {
  std::size_t states = 0;       ///< distinct states interned (g0 included)
  std::size_t interned = 0;     ///< Intern() calls
  std::size_t transitions = 0;  ///< transitions recorded
};

/// Bidirectional map between geometric states and symbols (see the file comment).
class StateMap {
 public:
  /// A map holding g0 = InitialState(world). The World must outlive the map.
  explicit StateMap(const World& world);
  StateMap(const StateMap&) = delete;
  StateMap& operator=(const StateMap&) = delete;

  /// The symbol of `state`: the existing one if an equal state (same Key()) was interned,
  /// else the next fresh "g<n>". Throws InvalidArgument if the vectors' sizes do not match
  /// the scene.
  std::string Intern(const GeometricState& state);
  /// The state of `symbol` (a copy). Throws InvalidArgument naming the symbol if it was
  /// never issued by this map.
  GeometricState state(const std::string& symbol) const;
  /// The symbol of `state` if it was interned, else nullopt.
  std::optional<std::string> Find(const GeometricState& state) const;
  bool Contains(const std::string& symbol) const;

  /// Keeps the motions of a transition (the first one recorded for a (from, to) pair wins).
  void RecordTransition(StateTransition transition);
  /// The transition from `from` to `to`, or nullopt.
  std::optional<StateTransition> FindTransition(const std::string& from,
                                                const std::string& to) const;

  std::size_t size() const;
  StateMapStats stats() const;
  const World& world() const { return *world_; }

 private:
  const World* world_;
  mutable std::mutex mutex_;
  std::vector<GeometricState> states_;  // by symbol number
  std::unordered_map<QuantisedKey, std::size_t, QuantisedKeyHash>
      by_key_;  // canonical key -> symbol number
  std::map<std::pair<std::string, std::string>, StateTransition> transitions_;
  std::size_t interned_ = 0;
};

/// Options of the stateful externs (defaults documented per field).
struct StateExternOptions {
  /// Region (scene `regions` name) where `place` samples poses; empty (default): the
  /// scene's first region. With no region, `place` returns none.
  std::string placement_region;
  /// `move`: each joint of the k-th sample is home + U(-move_spread, move_spread), clamped
  /// to the joint limits (rad; default 0.5).
  double move_spread = 0.5;
};

/// The names RegisterStateExterns binds.
const std::vector<std::string>& StateExternNames();

/// Binds the stateful externs on `registry`, answered by `world`, interning into `states`
/// (which must be built on the same WorldModel). The extern* cache of `registry` is only valid
/// with this `states` map: do not share it with a registry bound to another map. Externs
/// throw InvalidArgument for an unknown symbol, robot, object or sample argument.
void RegisterStateExterns(planner::ExternRegistry& registry, std::shared_ptr<const World> world,
                          std::shared_ptr<StateMap> states, StateExternOptions options = {});

/// Whether the task's domain uses a stateful extern (then ReplayStatePlan replays it).
bool UsesStateExterns(const planner::Task& task);
/// The domain's state-symbol function: the 0-ary function whose value type is the first
/// argument type of a stateful extern the domain declares; empty if none.
std::string StateSymbolFunction(const planner::Task& task);
/// The value of the state-symbol function in `task`'s initial knowledge ("g0" for a
/// scenario's problem, the symbol ProgressTask kept for a progressed task); empty if the
/// domain has none or the value is not known.
std::string InitialStateSymbol(const planner::Task& task);
/// The state symbols an executed prefix went through: element 0 is InitialStateSymbol(task),
/// element i + 1 the symbol after steps[i] (unchanged by an observation). This is how a
/// replan finds the transitions the executor already ran (their motions, in the StateMap).
/// Throws InvalidArgument if the domain has no state-symbol function, and whatever
/// planner::ProgressTask throws for a step that does not progress the task. Cost: one
/// ProgressTask (one grounding) per step.
std::vector<std::string> StateSymbolsAlong(const planner::Task& task,
                                           std::span<const planner::ExecutedStep> steps,
                                           const planner::ExternRegistry& registry);

/// Replays every branch of a plan of a stateful domain: ValidatePlan (with `registry`)
/// traces the state symbol function (the 0-ary function whose value type is the first
/// argument type of the domain's stateful externs) before and after every action node; each
/// action that changes it is replayed by its recorded transition: every step starts where
/// the state puts its robot, stays within the joint limits, and its motion is checked
/// densely against the exact meshes (FCL, original triangles, no ε) of the statics, the
/// other robots and objects as in its state. Never throws for an invalid plan (see
/// ReplayResult::error).
ReplayResult ReplayStatePlan(const World& world, const StateMap& states, const planner::Task& task,
                             const planner::PlanTree& plan,
                             const planner::ExternRegistry& registry);

}  // namespace kaboum::tamp
