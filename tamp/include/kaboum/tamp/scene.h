#pragma once
/// @file
/// Scene files: the geometric half of a robot task (the symbolic half is the .kab domain and
/// problem). A scene lists robots (URDF path, base pose, tool link, home configuration,
/// grasps), object types (shape), objects (type, pose, symbolic name), named locations
/// (placement poses), regions (boxes), static obstacles, ε and sampling settings. The JSON
/// schema is documented in docs/scenes.md.
///
/// Units are SI (metres, radians); every pose is X_WF (frame F in the world frame W) unless
/// the field name says otherwise (`X_OT`: tool frame in the object frame). Loading validates
/// every field and throws kaboum::ParseError naming the file and the JSON pointer of the
/// bad field (e.g. `/objects/2/pose/xyz/1`), the bad value and what was expected.

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kaboum/common/error.h"

namespace kaboum::tamp {

/// A rigid pose X_AB (maps B coordinates to A); metres and radians.
using Pose = Eigen::Isometry3d;

/// A primitive solid in its own frame, centred at the origin (cylinders along z).
struct Shape {
  enum class Kind { kBox, kCylinder, kSphere };
  Kind kind = Kind::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< box: full extents (m)
  double radius = 0;                               ///< cylinder, sphere (m)
  double length = 0;                               ///< cylinder: full length along z (m)
};

/// How one robot grasps one object type.
struct GraspSpec {
  std::string object_type;
  /// The robot's tool frame in the object frame at the grasp.
  Pose X_OT = Pose::Identity();
  /// Pre-grasp offset of the tool, in the tool frame (m): the approach starts at
  /// X_OT * Translation(approach) and moves straight to X_OT.
  Eigen::Vector3d approach = Eigen::Vector3d(0, 0, -0.08);
  /// Number of rotations of X_OT about the object's z axis tried (1 = only X_OT); useful
  /// for rotationally symmetric objects.
  int yaw_samples = 1;
};

/// One robot of the scene.
struct RobotSpec {
  std::string name;                 ///< symbolic name (a planner constant)
  std::filesystem::path urdf;       ///< absolute after loading
  Pose X_WB = Pose::Identity();     ///< base (URDF root link) in the world
  std::string tool_link;            ///< empty: deepest leaf
  std::vector<double> home;         ///< initial configuration; empty: zeros
  std::vector<GraspSpec> grasps;    ///< per object type
  /// Joint limit overrides by joint name (rad or m), e.g. to keep a mobile base in front
  /// of a table; must lie inside the URDF's limits.
  std::map<std::string, std::pair<double, double>> limits;
  /// The JSON pointer the model fields came from: "/robots/i", or "/robots/i/prefer/k" when
  /// a preferred alternative (whose URDF exists) was chosen.
  std::string field;
};

/// A kind of object: its exact shape and properties read by generic externs.
struct ObjectTypeSpec {
  std::string name;
  Shape shape;
  /// Free-form symbolic tags (e.g. "bearing", "pipe") available to the problem generator.
  std::vector<std::string> tags;
};

/// One object instance.
struct ObjectSpec {
  std::string name;       ///< symbolic name
  std::string type;       ///< key into Scene::object_types
  Pose X_WO = Pose::Identity();
  std::string location;   ///< optional: the named location it stands at initially
};

/// A named placement pose (where an object's frame goes when placed there).
struct LocationSpec {
  std::string name;
  Pose X_WL = Pose::Identity();
  /// The JSON pointer of its pose ("/locations/i/pose") and that value's file:line:column
  /// (0:0 for a scene built in code), for findings about it.
  std::string field;
  SourceLocation where;
};

/// An axis-aligned box in its own frame (X_WR at its centre), used for inclusion tests.
struct RegionSpec {
  std::string name;
  Pose X_WR = Pose::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< full extents (m), all > 0
};

/// A fixed obstacle (table, wall).
struct StaticSpec {
  std::string name;
  Shape shape;
  Pose X_WS = Pose::Identity();
};

/// One relative pose of two object types in an assembly: `child` at X_PC in `parent`'s frame.
struct AssemblySpec {
  std::string parent_type;
  std::string child_type;
  Pose X_PC = Pose::Identity();
  /// Optional: the location where one robot holds the parent while another inserts the
  /// child (bimanual assembly); empty if the parent rests on the table.
  std::string site;
};

/// How a symbolic action executes (and is replayed for validation): which motion primitive
/// it runs and which action arguments (0-based) name the robot, the object and the
/// location. Actions not listed have no motion (sensing, symbolic bookkeeping).
struct ActionBindingSpec {
  enum class Motion {
    kNone, kPick, kPlace, kGrasp, kTransfer, kTransferUpright,
    kReturn,            ///< place the held object back at its initial pose
    kAssemble,          ///< insert the held object into `parent_arg` resting where it is
    kAssembleBimanual,  ///< `robot_arg` presents `parent_arg` at the assembly site,
                        ///< `robot2_arg` inserts the object it holds (`object_arg`)
    kHandover,          ///< `robot_arg` presents the object at a handover pose, `robot2_arg` takes it
  };
  std::string action;
  Motion motion = Motion::kNone;
  int robot_arg = -1;     ///< -1: the first robot that can do it
  int object_arg = -1;
  int location_arg = -1;  ///< kPlace / kTransfer*: the destination
  bool drop = false;      ///< after the motion the held object leaves the scene (REMOVE)
  int parent_arg = -1;    ///< kAssemble*: the object receiving the held one
  int robot2_arg = -1;    ///< kAssembleBimanual, kHandover: the second robot
};

/// Sampling and motion settings (documented defaults).
struct SamplingSpec {
  unsigned seed = 1;             ///< RNG seed for IK restarts and placement sampling
  int ik_restarts = 24;          ///< random restarts of numeric IK per query (≥ 1)
  int placement_samples = 12;    ///< candidate poses per region for placement sampling (≥ 1)
  double lift_height = 0.15;     ///< vertical retreat after grasp / before place (m, > 0)
  double validation_step = 0.005;  ///< dense replay: max tool displacement per sample (m)
  double handover_height = 0.35;   ///< handover poses: height above the robots' mean base (m)
  int handover_samples = 8;        ///< handover poses: yaw samples about the vertical (≥ 1)
  /// Transit segments (joint-space moves between two configurations, e.g. home → above a
  /// pre-grasp): kDirect joins them by joint interpolation; kSampling plans around
  /// obstacles with a sampling-based planner (kaboum/tamp/transit.h) when the direct
  /// segment's swept volume collides with the statics or the other robots.
  enum class Transit { kDirect, kSampling };
  Transit transit = Transit::kDirect;
  std::string transit_planner = "RRTConnect";  ///< "RRTConnect" or "RRT" (OMPL)
  double transit_time_limit = 2.0;              ///< per planned transit (s, > 0, wall clock)
  int transit_max_states = 5000;                ///< samples drawn per planned transit (≥ 1)
  bool transit_simplify = true;                 ///< shortcut the planned path (re-checked)
};

/// A whole scene. Plain data; see LoadScene for validation.
struct Scene {
  std::filesystem::path source;  ///< the file it came from (for messages), may be empty
  double epsilon = 0.01;         ///< ε of the bounded predicates (m, > 0)
  SamplingSpec sampling;
  std::vector<RobotSpec> robots;
  std::map<std::string, ObjectTypeSpec> object_types;
  std::vector<ObjectSpec> objects;
  std::vector<LocationSpec> locations;
  std::vector<RegionSpec> regions;
  std::vector<StaticSpec> statics;
  std::vector<AssemblySpec> assemblies;
  std::vector<ActionBindingSpec> actions;

  const RobotSpec* FindRobot(const std::string& name) const;
  const ObjectSpec* FindObject(const std::string& name) const;
  const LocationSpec* FindLocation(const std::string& name) const;
  const RegionSpec* FindRegion(const std::string& name) const;
  const ActionBindingSpec* FindAction(const std::string& name) const;
  /// The assembly of `child_type` into `parent_type`, or nullptr.
  const AssemblySpec* FindAssembly(const std::string& parent_type, const std::string& child_type) const;
};

/// Parses and validates scene JSON. `source` names the text in messages and is the base
/// for relative URDF paths (its parent folder). Throws kaboum::ParseError
/// ("file:line:col: error: /json/pointer: message") for syntax errors, missing or unknown
/// fields, wrong types, NaN/inf numbers, non-unit quaternions, ε ≤ 0, zero-volume regions,
/// unknown object types or robots, duplicate names; kaboum::IoError when a URDF is missing.
Scene ParseScene(const std::string& json_text, const std::filesystem::path& source);

/// Reads `path` and calls ParseScene. Throws kaboum::IoError if it cannot be read.
Scene LoadScene(const std::filesystem::path& path);

}  // namespace kaboum::tamp
