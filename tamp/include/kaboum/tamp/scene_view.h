#pragma once
/// @file
/// The 3D views' scene document (JSON): what `kaboum view` serves at /api/scene and the live
/// page of `kaboumd --http` at /scene, drawn by web/page/scene.js:
///   {"name", "epsilon",
///    "robots": [{"name", "base": POSE, "joints": [NAME...], "home": [q...], "tool_link",
///                "links": [{"name", "pose": POSE (at home), "mesh": MESH, "pieces":
///                [PIECE...]}]}],
///    "objects": [{"name", "type", "pose", "mesh", "pieces"}],
///    "statics": [{"name", "pose", "mesh", "pieces"}],
///    "regions": [{"name", "pose", "size": [x, y, z]}],
///    "locations": [{"name", "pose"}]}
/// POSE = {"p": [x, y, z], "q": [x, y, z, w]} (world frame), MESH = {"vertices": [x, y, z, ...],
/// "triangles": [i, j, k, ...]}, PIECE = {"name": "<body>/piece_<i>", "vertices": [...]} (a
/// convex piece of the bounded model: the hull of its vertices).
///
/// Thread safety: free functions on an immutable World (safe).

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kaboum/tamp/world.h"

namespace kaboum::tamp {

/// POSE of X.
nlohmann::json PoseJson(const Pose& X);
/// Points as one flat array [x, y, z, x, y, z, ...].
nlohmann::json PointsJson(const std::vector<Eigen::Vector3d>& points);
/// The scene document of `world`, named `name`.
nlohmann::json SceneViewJson(const World& world, const std::string& name);
/// The world poses (POSE) of robot r's links at q, in the order of the scene document's links.
/// Throws InvalidArgument when q does not have the robot's number of degrees of freedom.
nlohmann::json LinkPosesJson(const World& world, int r, const Eigen::VectorXd& q);

}  // namespace kaboum::tamp
