#include "kaboum/tamp/world_model.h"

#include <algorithm>
#include <cmath>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/geometry/urdf_loader.h"

namespace kaboum::tamp {

namespace g = kaboum::geometry;

namespace {

constexpr int kCylinderSides = 24;
g::TriangleMesh CylinderMesh(double radius, double length) {
  // Vertices at r / cos(π / N): the polygon's edges touch the circle, so it encloses it.
  const double R = radius / std::cos(M_PI / kCylinderSides);
  g::TriangleMesh mesh;
  for (int side = 0; side < 2; ++side)
    for (int i = 0; i < kCylinderSides; ++i) {
      const double a = 2.0 * M_PI * i / kCylinderSides;
      mesh.vertices.emplace_back(R * std::cos(a), R * std::sin(a), (side ? 0.5 : -0.5) * length);
    }
  const auto N = static_cast<std::uint32_t>(kCylinderSides);
  mesh.vertices.emplace_back(0, 0, -0.5 * length);
  mesh.vertices.emplace_back(0, 0, 0.5 * length);
  for (std::uint32_t i = 0; i < N; ++i) {
    const std::uint32_t j = (i + 1) % N;
    mesh.triangles.push_back({i, j, N + j});
    mesh.triangles.push_back({i, N + j, N + i});
    mesh.triangles.push_back({2 * N, j, i});
    mesh.triangles.push_back({2 * N + 1, N + i, N + j});
  }
  return mesh;
}

g::TriangleMesh SphereMesh(double radius) {
  // An icosphere has its vertices on the sphere; scale it so every face plane lies at
  // least `radius` from the centre (then the mesh encloses the sphere).
  g::TriangleMesh mesh = g::MakeIcosphere(radius, 2);
  double d_min = radius;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a).normalized();
    d_min = std::min(d_min, std::abs(n.dot(a)));
  }
  for (auto& v : mesh.vertices) v *= radius / d_min;
  return mesh;
}

g::BoundedBody HullBody(const g::TriangleMesh& mesh) {
  return g::MakeBoundedBody({g::ComputeConvexHull(mesh.vertices)});
}

}  // namespace

g::TriangleMesh ShapeMesh(const Shape& s) {
  switch (s.kind) {
    case Shape::Kind::kBox:
      return g::MakeBox(0.5 * s.size, 1);
    case Shape::Kind::kCylinder:
      return CylinderMesh(s.radius, s.length);
    case Shape::Kind::kSphere:
      return SphereMesh(s.radius);
  }
  KABOUM_DEMAND(false);
  return {};
}

namespace {

// The URDF's model with the scene's joint-limit overrides applied (RobotModel is immutable:
// rebuild it from its links and joints).
g::RobotModel NarrowLimits(g::RobotModel model, const RobotSpec& spec, const std::string& at) {
  if (spec.limits.empty()) return model;
  std::vector<g::Joint> joints = model.joints();
  for (const auto& [name, limits] : spec.limits) {
    const int j = model.FindJoint(name);
    if (j < 0 || model.dof_of_joint(j) < 0)
      throw InvalidArgument(at + "/limits/" + name + ": \"" + name +
                            "\" is not a moving joint of robot " + model.name());
    g::Joint& joint = joints[j];
    if (limits.first < joint.lower || limits.second > joint.upper || limits.first > limits.second)
      throw InvalidArgument(at + "/limits/" + name + ": [" + std::to_string(limits.first) + ", " +
                            std::to_string(limits.second) +
                            "] must be an interval within the URDF limits [" +
                            std::to_string(joint.lower) + ", " + std::to_string(joint.upper) + "]");
    joint.lower = limits.first;
    joint.upper = limits.second;
  }
  const std::string tool = model.links()[model.tool_link()].name;
  return g::RobotModel(model.name(), model.links(), std::move(joints), tool);
}

}  // namespace

WorldModel::WorldModel(Scene scene, WorldOptions options)
    : scene_(std::move(scene)), options_(options) {
  const std::string file = scene_.source.string() + ": error: ";
  // The link model spends what the swept volume and the GJK margin leave of ε (see
  // link_epsilon()); the decomposition accepts [1e-4, 1] m.
  if (!(scene_.epsilon >= 2e-4 && scene_.epsilon <= 2))
    throw InvalidArgument(file + "/epsilon: " + std::to_string(scene_.epsilon) +
                          " m is outside [2e-4, 2] m (the link models are decomposed within "
                          "epsilon/2, which must lie in [1e-4, 1] m)");
  const double link_eps = link_epsilon();
  for (std::size_t i = 0; i < scene_.robots.size(); ++i) {
    const RobotSpec& spec = scene_.robots[i];
    const std::string at = spec.field.empty() ? "/robots/" + std::to_string(i) : spec.field;
    Robot rd;
    try {
      g::UrdfLoadOptions load;
      load.tool_link = spec.tool_link;
      load.decomposition_epsilon = link_eps;
      rd.model =
          std::make_unique<g::RobotModel>(NarrowLimits(g::LoadUrdf(spec.urdf, load), spec, at));
    } catch (const InvalidArgument& e) {
      const std::string what = e.what();
      throw InvalidArgument(file + (what.rfind(at, 0) == 0 ? what : at + "/urdf: " + what));
    } catch (const Error& e) {
      throw InvalidArgument(file + at + "/urdf: " + e.what());
    }
    const g::RobotModel& model = *rd.model;
    rd.X_WB = spec.X_WB;
    Eigen::VectorXd q = Eigen::VectorXd::Zero(model.num_dofs());
    if (!spec.home.empty()) {
      if (static_cast<int>(spec.home.size()) != model.num_dofs())
        throw InvalidArgument(file + at + "/home: expected " + std::to_string(model.num_dofs()) +
                              " joint values, got " + std::to_string(spec.home.size()));
      for (int d = 0; d < model.num_dofs(); ++d) q[d] = spec.home[d];
    }
    const Eigen::VectorXd& lo = model.lower_limits();
    const Eigen::VectorXd& hi = model.upper_limits();
    for (int d = 0; d < model.num_dofs(); ++d) {
      if (q[d] < lo[d] || q[d] > hi[d])
        throw InvalidArgument(file + at + "/home/" + std::to_string(d) + ": " +
                              std::to_string(q[d]) + " is outside the joint limits [" +
                              std::to_string(lo[d]) + ", " + std::to_string(hi[d]) + "]");
    }
    rd.home = q;
    rd.bounded = std::make_unique<g::BoundedRobot>(model);
    rd.exact = std::make_unique<g::ExactRobot>(model);
    for (std::size_t l = 0; l < model.num_links(); ++l) {
      rd.rigid_with_root.push_back(model.dofs_moving(static_cast<int>(l)).empty());
      if (!model.links()[l].convex.empty())
        rd.reach = std::max(rd.reach, model.link_reach(static_cast<int>(l)));
    }
    robots_.push_back(std::move(rd));
  }
  for (const auto& [name, spec] : scene_.object_types) {
    ObjectType td;
    const g::TriangleMesh mesh = ShapeMesh(spec.shape);
    td.body = HullBody(mesh);
    td.exact = std::make_unique<g::ExactMesh>(mesh);
    for (const auto& v : mesh.vertices) td.radius = std::max(td.radius, v.norm());
    types_.emplace(name, std::move(td));
  }
  std::vector<g::BoundedScene::Body> statics;
  for (const auto& s : scene_.statics) {
    const g::TriangleMesh mesh = ShapeMesh(s.shape);
    statics.push_back({s.name, HullBody(mesh), s.X_WS});
    static_meshes_.emplace_back(mesh);
  }
  statics_scene_ = std::make_unique<g::BoundedScene>(std::move(statics));
  for (int r = 0; r < num_robots(); ++r) {
    std::vector<g::BoundedScene::Body> others;
    for (int o = 0; o < num_robots(); ++o) {
      if (o == r) continue;
      const g::RobotModel& model = *robots_[o].model;
      const std::vector<Pose> poses = LinkPoses(o, robots_[o].home);
      for (std::size_t l = 0; l < model.num_links(); ++l) {
        if (!model.links()[l].convex.empty())
          others.push_back({model.links()[l].name,
                            robots_[o].bounded->link_body(static_cast<int>(l)), poses[l]});
        if (const g::ExactMesh* mesh = robots_[o].exact->link_mesh(static_cast<int>(l)))
          robots_[r].others_exact.emplace_back(mesh, poses[l]);
      }
    }
    others_scene_.push_back(std::make_unique<g::BoundedScene>(std::move(others)));
  }
}

double WorldModel::link_epsilon() const {
  return g::LinkModelEpsilon(scene_.epsilon, predicate_margin());
}

int WorldModel::FindRobot(const std::string& name) const {
  for (int i = 0; i < num_robots(); ++i)
    if (scene_.robots[i].name == name) return i;
  return -1;
}

Pose WorldModel::ToolPose(int r, const Eigen::VectorXd& q) const {
  return robots_.at(r).X_WB * g::ComputeToolPose(*robots_.at(r).model, q);
}

std::vector<Pose> WorldModel::LinkPoses(int r, const Eigen::VectorXd& q) const {
  std::vector<Pose> poses;
  g::ComputeLinkPoses(*robots_.at(r).model, robots_.at(r).X_WB, q, &poses);
  return poses;
}

TransitProblem WorldModel::MakeTransitProblem(int r, const Eigen::VectorXd& q_start,
                                              const Eigen::VectorXd& q_goal,
                                              const std::optional<Held>& held) const {
  if (r < 0 || r >= num_robots())
    throw InvalidArgument("MakeTransitProblem: robot " + std::to_string(r) + " is not in [0, " +
                          std::to_string(num_robots()) + ")");
  TransitProblem p;
  p.robot = robots_[r].bounded.get();
  p.X_WB = robots_[r].X_WB;
  p.statics = statics_scene_.get();
  if (others_scene_[r]->num_pieces() > 0) p.obstacles.push_back(others_scene_[r].get());
  if (held) {
    if (!types_.count(held->object_type))
      throw InvalidArgument("MakeTransitProblem: unknown object type \"" + held->object_type +
                            "\"");
    p.held = g::HeldObject{robot(r).tool_link(), &type_body(held->object_type), held->X_TO};
  }
  p.epsilon = scene_.epsilon;
  p.margin = predicate_margin();
  p.q_start = q_start;
  p.q_goal = q_goal;
  return p;
}

TransitOptions WorldModel::transit_options() const {
  TransitOptions o;
  o.planner = ParseTransitPlanner(scene_.sampling.transit_planner);
  o.time_limit = scene_.sampling.transit_time_limit;
  o.max_states = scene_.sampling.transit_max_states;
  o.seed = scene_.sampling.seed;
  o.simplify = scene_.sampling.transit_simplify;
  return o;
}

}  // namespace kaboum::tamp
