#pragma once
/// @file
/// A scene and its plan as one glTF 2.0 binary (.glb), viewable in any glTF viewer and in
/// the 3D view's page (`kaboum scenario run DIR --gltf out.glb`).
///
/// The scene: a root node "kaboum" turning the scene's z-up frame into glTF's y-up one;
/// under it one node per robot (at its base pose) holding its links as a kinematic tree
/// (node "<robot>/<link>" carrying the link's collision mesh, its local transform the
/// parent joint's origin times the joint's motion, at the robot's home configuration); one
/// node per object, static obstacle and region (a translucent box), and an empty node per
/// named location.
///
/// The plan: one animation per root-to-goal path of the tree ("branch <i>: obs = outcome,
/// ..."), in depth-first order of the outcomes. It runs the path's replayed motions one
/// after the other, each at its waypoints' times (WaypointTimes, trajectory_export.h), as
/// LINEAR keyframes of every moving joint's link node (rotation; translation for
/// prismatic joints) and of every object (translation and rotation: carried with the tool
/// while held, left where released). Every animation starts from the scene's initial state
/// and animates every such node, so switching animations resets the scene.
///
/// Thread safety: a free function of immutable inputs (safe).

#include <cstddef>
#include <string>
#include <vector>

#include "kaboum/planner/plan_tree.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {

/// Options of PlanToGlb.
struct GltfOptions {
  /// The most root-to-goal paths (animations) exported; a plan with more is refused.
  std::size_t max_branches = 1024;
};

/// The .glb bytes of `world`'s scene and `plan`'s branches, whose motions come from
/// `replayed` (ReplayPlan's record; a plan node missing from it has no motion). An empty
/// plan gives the scene alone. Throws InvalidArgument for a plan with more than
/// options.max_branches paths, naming both counts.
std::string PlanToGlb(const World& world, const planner::PlanTree& plan,
                      const std::vector<ReplayedAction>& replayed, const GltfOptions& options = {});

}  // namespace kaboum::tamp
