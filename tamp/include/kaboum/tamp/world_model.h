#pragma once
/// @file
/// The immutable part of a World: a preprocessed scene on kaboum::geometry. Robots loaded
/// with geometry's URDF loader (primitive or mesh collision geometry; one RobotModel per
/// robot), bounded bodies and exact meshes of every object type and static obstacle, and
/// the other robots at home as bounded scenes. Built once per scene and shared read-only
/// (std::shared_ptr<const WorldModel>) by every request; the motion and check functions
/// (motions.h, motion_check.h) read it and keep their memo tables in a WorldCache.
///
/// Links rigidly attached to a robot's root (standing on the table) are not checked
/// against statics; there are no self-collision checks.
/// Thread safety: immutable after construction, so safe from any number of threads.

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/predicates.h"
#include "kaboum/geometry/robot_model.h"
#include "kaboum/tamp/motion.h"
#include "kaboum/tamp/scene.h"
#include "kaboum/tamp/transit.h"

namespace kaboum::tamp {

/// Options of a World.
struct WorldOptions {
  /// false (default): predicates on bounding swept volumes (GJK on convex sets, see
  /// WorldModel::link_epsilon for the ε budget);
  /// true: the exact-geometry variant (dense replay against the original triangles with
  /// FCL), for the paper's table 3 comparison.
  bool exact_predicates = false;
};

/// The triangles of a primitive shape in its own frame: boxes exactly, cylinders as the
/// circumscribed 24-gon prism, spheres as a circumscribed icosphere (both enclose the
/// primitive). These are the "original meshes" of the exact baseline; the bounded model of
/// a shape is their convex hull.
geometry::TriangleMesh ShapeMesh(const Shape& shape);

/// A preprocessed scene: robots, object types, statics and their exact meshes.
class WorldModel {
 public:
  /// One robot's preprocessed geometry.
  struct Robot {
    std::unique_ptr<geometry::RobotModel> model;  ///< joint limits narrowed by the scene's `limits`
    std::unique_ptr<geometry::BoundedRobot> bounded;
    std::unique_ptr<geometry::ExactRobot> exact;
    Pose X_WB = Pose::Identity();  ///< base pose
    Eigen::VectorXd home;
    /// Per link: no moving joint between it and the root (it stands on the statics, so
    /// such links are not checked against them).
    std::vector<bool> rigid_with_root;
    double reach = 0;  ///< max link_reach over links with geometry
    /// The other robots' links at their homes (exact meshes, world poses).
    std::vector<std::pair<const geometry::ExactMesh*, Pose>> others_exact;
  };
  /// One object type's bounded body (convex hull of ShapeMesh, object frame) and mesh.
  struct ObjectType {
    geometry::BoundedBody body;
    std::unique_ptr<geometry::ExactMesh> exact;
    double radius = 0;  ///< of the bounding sphere around the object frame origin
  };

  /// Loads every robot (mesh links decomposed within link_epsilon(), cached on disk by
  /// geometry) and preprocesses every body. Throws InvalidArgument naming the field (e.g.
  /// "/epsilon" when ε/2 is outside the decomposition's [1e-4, 1] m, "/robots/0/home") for
  /// a home configuration of the wrong size or outside the limits; rethrows
  /// geometry::LoadUrdf errors prefixed with the robot's field.
  WorldModel(Scene scene, WorldOptions options);
  WorldModel(const WorldModel&) = delete;
  WorldModel& operator=(const WorldModel&) = delete;

  const Scene& scene() const { return scene_; }
  const WorldOptions& options() const { return options_; }
  int num_robots() const { return static_cast<int>(robots_.size()); }
  /// Robot `r`'s preprocessed geometry; `r` in [0, num_robots()).
  const Robot& robot_data(int r) const { return robots_.at(r); }
  const geometry::RobotModel& robot(int r) const { return *robot_data(r).model; }
  const Eigen::VectorXd& home(int r) const { return robot_data(r).home; }
  /// The index of the robot named `name`, or -1.
  int FindRobot(const std::string& name) const;
  /// An object type's preprocessed geometry (throws std::out_of_range for an unknown type).
  const ObjectType& type_data(const std::string& name) const { return types_.at(name); }
  const geometry::BoundedBody& type_body(const std::string& name) const {
    return type_data(name).body;
  }
  /// The exact meshes of the scene's statics, indexed like scene().statics.
  const std::vector<geometry::ExactMesh>& static_meshes() const { return static_meshes_; }
  /// The static obstacles as one bounded scene (world frame).
  const geometry::BoundedScene& statics_scene() const { return *statics_scene_; }
  /// The other robots (all but `r`) standing at their homes, as one bounded scene.
  const geometry::BoundedScene& others_at_home_scene(int r) const { return *others_scene_.at(r); }
  /// The tool pose X_WT of robot `r` at q (world frame).
  Pose ToolPose(int r, const Eigen::VectorXd& q) const;
  /// Link poses X_WL of robot `r` at q (world frame), indexed like robot(r).links().
  std::vector<Pose> LinkPoses(int r, const Eigen::VectorXd& q) const;

  /// The ε budget of the bounded collision predicates (scene ε, m): a swept volume spends
  /// ε/2 on path discretisation (geometry/swept_volume.h), the GJK margin is
  /// predicate_margin() = 0 (every model already encloses its shape), and mesh links are
  /// decomposed within link_epsilon() = geometry::LinkModelEpsilon(ε, margin) = ε/2, so a
  /// false alarm has an exact distance ≤ ε: the predicates are ε-precise by construction.
  /// Primitive links and object shapes are exact hulls (no model error).
  double predicate_margin() const { return 0.0; }
  double link_epsilon() const;

  /// A TransitProblem (transit.h) for robot `r` from q_start to q_goal among the statics
  /// and the other robots at home, holding `held`; borrows this model's bodies (valid while
  /// it lives) and uses the scene's ε and predicate_margin().
  TransitProblem MakeTransitProblem(int r, const Eigen::VectorXd& q_start,
                                    const Eigen::VectorXd& q_goal,
                                    const std::optional<Held>& held = std::nullopt) const;
  /// The scene's transit settings (sampling.transit_*) as TransitOptions; the seed is the
  /// scene's sampling.seed.
  TransitOptions transit_options() const;

 private:
  Scene scene_;
  WorldOptions options_;
  std::vector<Robot> robots_;
  std::map<std::string, ObjectType> types_;
  std::vector<geometry::ExactMesh> static_meshes_;
  std::unique_ptr<geometry::BoundedScene> statics_scene_;
  std::vector<std::unique_ptr<geometry::BoundedScene>> others_scene_;  // per robot
};

}  // namespace kaboum::tamp
