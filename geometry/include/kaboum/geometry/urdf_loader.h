#pragma once
/// @file
/// Loading robots from URDF (urdfdom, with a TinyXML pre-pass for precise diagnostics).
/// Supports revolute, continuous, prismatic, fixed and mimic joints, joint limits, and
/// collision geometry given as meshes (any format assimp reads), boxes, cylinders and
/// spheres. Each link's convex model is one convex hull per collision element (it encloses
/// the element exactly; `Link::convex_error` is 0 for primitives and +inf for meshes,
/// whose hull may stick out of a non-convex mesh), or, with
/// UrdfLoadOptions::decomposition_epsilon > 0, a bounding convex decomposition of each mesh. Mesh paths are resolved against the
/// URDF's folder (relative), `packages` (package://name/...), or taken as absolute, and must
/// resolve inside one of the allowed roots.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "kaboum/geometry/robot_model.h"

namespace kaboum::geometry {

/// How LoadUrdf finds and checks mesh files and picks the tool link.
struct UrdfLoadOptions {
  /// Folders mesh files must resolve into (after following symlinks). Empty (default):
  /// the parent of the URDF's folder (the usual robot package layout urdf/ + meshes/).
  std::vector<std::filesystem::path> allowed_roots;
  /// package://<name>/... resolves to packages[name]/... Default: none.
  std::map<std::string, std::filesystem::path> packages;
  /// Tool link name; empty (default) picks the deepest leaf link.
  std::string tool_link;
  /// Use <collision> geometry (default) or <visual> geometry.
  bool use_visual = false;
  /// > 0: mesh elements get geom1's bounding convex decomposition with this ε (m) instead
  /// of one hull, and `Link::convex_error` = ε. 0 (default): one hull per element (fast;
  /// seconds per link otherwise).
  double decomposition_epsilon = 0.0;
  /// Segments of the polygon that circumscribes a <cylinder> (default 24, range ≥ 3).
  int cylinder_segments = 24;
};

/// Loads a robot from a URDF file.
/// Throws kaboum::IoError if the file or a mesh cannot be read; kaboum::ParseError
/// (file:line:column) for malformed XML or a bad element (missing name, unknown joint
/// type, reversed limits, kinematic loop, ...); kaboum::InvalidArgument when a mesh path
/// escapes the allowed roots or names an unknown package. Every message names the file,
/// the element and the problem.
RobotModel LoadUrdf(const std::filesystem::path& urdf_file, const UrdfLoadOptions& options = {});

/// Like LoadUrdf on in-memory text. `source` names the text in messages and its folder is
/// the base of relative mesh paths.
RobotModel ParseUrdf(const std::string& xml, const std::filesystem::path& source,
                     const UrdfLoadOptions& options = {});

}  // namespace kaboum::geometry
