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
/// The plan's motions are tamp's (kaboum/tamp/driver_parts.h: MotionsForPlan,
/// StateMotionsForPlan); the daemon attaches them to the branches it dispatches.
///
/// Thread safety: free functions; the World is immutable and safe to share (world.h).

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "kaboum/tamp/driver_parts.h"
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
/// KnowledgeBackend reports one request's (its tamp::QueryContext), not the World's.
nlohmann::json GeometryStatsToJson(const tamp::GeometryStats& stats);
/// Adds the parts of `motions` (MotionsForPlan) to the steps of `branches`
/// (protocol::SplitIntoBranches) as step["parts"], with step["moves"] = true (the follower
/// refuses a moving step that arrives without its parts).
void AttachMotions(std::vector<nlohmann::json>& branches, const nlohmann::json& motions);

}  // namespace kaboum::server
