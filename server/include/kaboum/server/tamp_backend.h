#pragma once
/// @file
/// TAMP scenes in kaboumd: a scene document that carries a `kaboum-scene/1` scene (the
/// scenarios' scene.json, docs/scenes.md) is preprocessed once into a tamp::World (robots,
/// bounding convex decompositions, bounded bodies) and answered by the generic robotics
/// externs (kaboum/tamp/externs.h) instead of fact tables.
///
/// The request's scene document (docs/system.md, "TAMP scenes"):
///   {"format": "kaboum-tamp-scene/1",
///    "dir": "bartender",            // folder of the scene, relative to the first scene root
///    "scene": "<scene.json text>"}  // verbatim (so loader messages keep line:column), or
///                                   // the scene as a JSON object
/// Relative paths in the scene (robot URDFs, `prefer` entries) resolve against
/// `<scene_roots[0]>/<dir>/scene.json`, exactly like `kaboum scenario run <dir>` offline.
/// Every URDF that is used must lie (after following symlinks) inside one of the scene
/// roots, one folder deep at least, so that its meshes (which geometry confines to the
/// parent of the URDF's folder) stay inside the roots too; `dir` must not escape the root.
///
/// The plan's motions: after planning, MotionsForPlan replays the plan tree through the
/// World (pick, grasp, place, transfer, return, assemble, bimanual assembly and handover
/// motions, as tamp::ReplayPlan chooses them; StateMotionsForPlan for a stateful domain:
/// the motions its state map recorded) and gives every step that moves an arm its driver
/// parts (robot, the certified joint waypoints, gripper command), which the executor
/// time-parameterises (drivers/plan_follower.h "parts").
///
/// Thread safety: free functions; the World is immutable and safe to share (world.h).

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kaboum/planner/validate.h"
#include "kaboum/tamp/state_map.h"
#include "kaboum/tamp/world.h"

namespace kaboum::server {

/// The format tag of a TAMP scene document.
inline constexpr const char* kTampSceneFormat = "kaboum-tamp-scene/1";

/// Whether a parsed scene document is a TAMP scene document (by its "format").
bool IsTampSceneDocument(const nlohmann::json& document);

/// A preprocessed TAMP scene.
struct TampScene {
  std::shared_ptr<const tamp::World> world;
  /// The scene text handed to the loader and the file name it was given.
  std::string scene_text;
  std::filesystem::path source;
  /// Content hash of the document and of every URDF the World loaded: the key of the
  /// scene's extern* cache (a changed robot file must not reuse old answers).
  std::string extern_cache_key;
  /// {"world": ..., "actions": {}} for the executor's simulated driver (simulated_driver.h):
  /// robots at home, locations (scene locations, "<object>@start" for objects placed by
  /// pose, "<robot>@home" = the tool position at home), objects, regions (bounding boxes).
  nlohmann::json execution;
};

/// Validates the document, resolves and confines its paths, loads the scene
/// (tamp::ParseScene, its message unchanged) and builds the World. Throws
/// InvalidArgument ("bad scene: ...") for a bad document, a `dir` or URDF outside the
/// scene roots, or no scene roots configured; ParseError / IoError / InvalidArgument from
/// the loader as they are. Cost: the World's preprocessing (seconds for mesh robots on a
/// cold geometry cache; geometry caches decompositions on disk).
TampScene LoadTampScene(const nlohmann::json& document,
                        const std::vector<std::filesystem::path>& scene_roots);

/// The geometry counters as JSON (the paper's table columns, tamp::GeometryStats names).
/// KnowledgeBackend reports one request's (tamp::World::StatsScope), not the World's.
nlohmann::json GeometryStatsToJson(const tamp::GeometryStats& stats);
/// One executed step of a plan prefix (for motions after a replan): action and arguments.
struct ExecutedAction {
  std::string action;
  std::vector<std::string> args;
};

/// Driver parts of every motion step of `tree` (protocol plan tree), keyed by node id:
/// [{"robot", "from": [q...], "path": [[q...]...], "move_to", "at", "grip", "object"}, ...].
/// Each part is one stretch of a certified motion (the waypoints the externs checked with
/// swept volumes): `from` is the configuration it starts at (the previous part's last
/// waypoint of that robot; the follower refuses to run it from anywhere else), `path` the
/// waypoints after it; it ends at location `move_to` (`at` [x, y, z] m, world frame, when
/// the name is not in the execution context: a release, handover or assembly pose) and
/// then grips or lets go of `object`. A part without a path only grips (the object where
/// the robot already is). A handover step has the giver's present, the taker's take (it
/// grips the object the giver holds) and the giver's retreat; a bimanual assembly has the
/// holder's present, the inserter's place and the holder's present reversed (so every
/// robot is home between steps, as the World's motions assume). The replay starts from
/// the scene's initial state advanced through `prefix` (already executed). Steps whose
/// action has no motion binding get none (symbolic); once a motion cannot be rebuilt the
/// rest of that branch gets none. Never throws for an unreplayable plan (it just stops
/// giving parts).
nlohmann::json MotionsForPlan(const tamp::World& world, const nlohmann::json& tree,
                              std::span<const ExecutedAction> prefix = {});

/// The same for a plan of a stateful domain (tamp/state_map.h): `trace` is
/// planner::ValidatePlan's trace of the state-symbol function
/// (tamp::StateSymbolFunction) indexed like the plan's nodes, whose ids in `tree` are
/// "n<index>" (server::PlanTreeToProtocol); each action node that changes the symbol gets
/// the parts of the transition `states` recorded for it (every motion starts where the
/// state puts its robot, so consecutive parts of a robot join). A replanned plan gives
/// `prefix_states`, the symbols the executed prefix went through (tamp::StateSymbolsAlong):
/// their transitions are replayed first (their parts already ran) so that the driver's
/// view (where each object lies, who holds it, each robot's last location) is the one the
/// executor is in when the new plan starts.
nlohmann::json StateMotionsForPlan(const tamp::World& world, const tamp::StateMap& states,
                                   const nlohmann::json& tree, const std::vector<planner::NodeTrace>& trace,
                                   std::span<const std::string> prefix_states = {});

/// Adds the parts of `motions` (MotionsForPlan) to the steps of `branches`
/// (protocol::SplitIntoBranches) as step["parts"].
void AttachMotions(std::vector<nlohmann::json>& branches, const nlohmann::json& motions);

}  // namespace kaboum::server
