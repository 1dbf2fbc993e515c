#pragma once
/// @file
/// A preprocessed scene: robots loaded from URDF, bounding bodies of every object and static
/// obstacle, and the generic motion and predicate primitives the externs are built from:
/// grasp reachability (IK), pick / place / upright-transfer motions (joint interpolation
/// through waypoints, Cartesian segments with a fixed tool orientation), their bounding
/// swept volumes (paper Eq. 2–3), and bounded collision / inclusion predicates. Every IK
/// answer, motion and swept volume is cached by its arguments.
///
/// Motions assume every other robot rests at its home configuration (robots act one at a
/// time). The robot root links (standing on the table) are not checked against statics.
/// Thread safety: const queries are safe from several threads (caches are locked).

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "kaboum/tamp/collision.h"
#include "kaboum/tamp/kinematics.h"
#include "kaboum/tamp/scene.h"

namespace kaboum::tamp {

/// Counters for the paper's table columns (seconds are wall-clock).
struct GeometryStats {
  long ik_calls = 0;
  double ik_seconds = 0;
  long path_calls = 0;
  double path_seconds = 0;
  double sweep_seconds = 0;
  long convex_bodies = 0;
  long collision_checks = 0;
  long positive_checks = 0;
  double collision_seconds = 0;
  double preprocessing_seconds = 0;
};

/// One held object during a motion: its type and pose in the tool frame.
struct Held {
  std::string object_type;
  Pose X_TO = Pose::Identity();
};

/// A motion of one robot: waypoints joined by joint interpolation. `held[i]` is what the
/// robot carries on segment i (waypoints i → i+1).
struct Motion {
  int robot = -1;
  std::vector<Eigen::VectorXd> waypoints;
  std::vector<std::optional<Held>> held;
  /// support[i]: on segment i the held object leaves or reaches its support surface, so it
  /// is not checked against static obstacles or objects there (it touches what it rests
  /// on; a support segment is one 2 cm step of a vertical lift or descent).
  std::vector<bool> support;
  bool empty() const { return waypoints.empty(); }
};

/// A bounding swept volume: ε-enlarged hulls of consecutive samples (paper §4.2).
struct SweptVolume {
  std::vector<ConvexBody> pieces;
  /// resting[i]: piece i is the held object on a support segment (leaving or reaching the
  /// surface it rests on); object predicates skip it, since it touches its support.
  std::vector<bool> resting;
};

/// How a motion moves an object between two poses.
enum class TransferMode { kJoint, kUpright };

/// Options of a World.
struct WorldOptions {
  /// false (default): predicates on bounding swept volumes (GJK on convex bodies, ε);
  /// true: the exact-geometry variant (dense replay against the original primitives with
  /// FCL), for the paper's table 3 comparison.
  bool exact_predicates = false;
};

/// A preprocessed scene and its motion / predicate primitives.
class World {
 public:
  /// Loads every robot and preprocesses every body. Throws InvalidArgument naming the field
  /// (e.g. "/robots/0/home") for a home configuration of the wrong size or outside the
  /// limits, and ("/locations/3") for a location no robot can reach with any of its grasps;
  /// rethrows ChainRobot::LoadUrdf errors prefixed with the robot's field.
  explicit World(Scene scene, WorldOptions options = {});

  const Scene& scene() const { return scene_; }
  const ChainRobot& robot(int i) const { return robots_[i]; }
  int num_robots() const { return static_cast<int>(robots_.size()); }
  int FindRobot(const std::string& name) const;
  const Eigen::VectorXd& home(int robot) const { return homes_[robot]; }
  const ObjectTypeSpec& type(const std::string& name) const { return scene_.object_types.at(name); }

  /// The pick motion of robot `r` for an object of `type` at X_WO: home → pre-grasp → grasp
  /// (free), then grasp → lifted → home (holding it). nullopt if no grasp is reachable.
  std::optional<Motion> PickMotion(int r, const std::string& type, const Pose& X_WO) const;
  /// The approach only: home → pre-grasp → grasp (free); the robot ends at the grasp.
  std::optional<Motion> GraspMotion(int r, const std::string& type, const Pose& X_WO) const;
  /// The place motion: home → above → placed (holding), then → pre-grasp retreat → home.
  std::optional<Motion> PlaceMotion(int r, const std::string& type, const Pose& X_WO) const;
  /// Starts at the grasp of X_from (the end of GraspMotion) and moves the object to X_to,
  /// releases it and returns home: kJoint interpolates joints through the
  /// lifted poses; kUpright follows Cartesian straight lines with the tool orientation fixed
  /// (so the object stays upright), sampled densely and checked for joint continuity.
  std::optional<Motion> TransferMotion(int r, const std::string& type, const Pose& X_from,
                                       const Pose& X_to, TransferMode mode) const;

  /// The bounding swept volume of `m` (cached by the motion's waypoints).
  std::shared_ptr<const SweptVolume> Sweep(const Motion& m) const;
  /// Bounded: does the sweep intersect an object of `type` at X_WO?
  bool SweepHitsObject(const SweptVolume& sweep, const std::string& type, const Pose& X_WO) const;
  /// Bounded: does the sweep hit a static obstacle or another robot at home? The robot's
  /// root link pieces are skipped against statics.
  bool SweepHitsEnvironment(const Motion& m, const SweptVolume& sweep) const;

  /// Exact dense replay (FCL, original primitives, no ε): does the motion collide with an
  /// object of `type` at X_WO?
  bool ExactMotionHitsObject(const Motion& m, const std::string& type, const Pose& X_WO) const;
  /// Exact dense replay against statics and the other robots at home.
  bool ExactMotionHitsEnvironment(const Motion& m) const;

  /// The predicate the externs use: does motion `m` hit an object of `type` at X_WO?
  /// Bounded or exact per WorldOptions; results are cached.
  bool MotionHitsObject(const Motion& m, const std::string& type, const Pose& X_WO) const;
  /// Likewise against statics and the other robots at home.
  bool MotionHitsEnvironment(const Motion& m) const;
  const WorldOptions& options() const { return options_; }

  /// ε-trimmed inclusion of an object of `type` at X_WO in `region`.
  bool Includes(const RegionSpec& region, const std::string& type, const Pose& X_WO) const;

  /// Counters since construction or ResetStats().
  GeometryStats stats() const;
  /// Distinct geometric states (grasp / placement configurations) computed so far.
  std::size_t num_geometric_states() const;
  void ResetStats() const;

 private:
  // approach: q_pre … q_grasp, lift: q_grasp … q_lift (dense Cartesian lines).
  struct GraspSolution {
    std::vector<Eigen::VectorXd> approach, lift;
    Pose X_TO;
  };
  std::optional<std::vector<Eigen::VectorXd>> CartesianLine(int r, const Pose& A, const Pose& B,
                                                           const Eigen::VectorXd& q_A,
                                                           long* ik_calls) const;
  std::optional<GraspSolution> SolveGrasp(int r, const std::string& type, const Pose& X_WO) const;
  std::vector<std::pair<Shape, Pose>> RobotShapes(int r, const Eigen::VectorXd& q, bool skip_root) const;
  std::vector<Eigen::VectorXd> DenseSamples(const Motion& m, std::size_t segment, double step_l1) const;
  double SweepStep(const Motion& m) const;

  static std::string MotionKey(const Motion& m);

  Scene scene_;
  WorldOptions options_;
  std::vector<ChainRobot> robots_;
  std::vector<Eigen::VectorXd> homes_;
  std::vector<ConvexBody> static_bodies_;
  std::vector<std::vector<ConvexBody>> robot_home_bodies_;  // per robot, all links at home
  mutable std::mutex mutex_;
  mutable GeometryStats stats_;
  mutable std::map<std::string, std::optional<GraspSolution>> grasp_cache_;
  mutable std::map<std::string, std::shared_ptr<const SweptVolume>> sweep_cache_;
  mutable std::map<std::string, bool> predicate_cache_;
};

/// A cache key for a pose (rounded to 1e-6 m / 1e-6 rad components).
std::string PoseKey(const Pose& X);

}  // namespace kaboum::tamp
