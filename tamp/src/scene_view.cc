#include "kaboum/tamp/scene_view.h"

#include <cstdint>

#include "kaboum/common/error.h"

namespace kaboum::tamp {

namespace {

using nlohmann::json;

json MeshJson(const geometry::TriangleMesh& mesh) {
  json triangles = json::array();
  for (const auto& t : mesh.triangles) {
    for (std::uint32_t i : t) triangles.push_back(i);
  }
  return {{"vertices", PointsJson(mesh.vertices)}, {"triangles", std::move(triangles)}};
}

json PiecesJson(const geometry::ConvexSet& pieces, const std::string& prefix) {
  json out = json::array();
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    out.push_back({{"name", prefix + "/piece_" + std::to_string(i)},
                   {"vertices", PointsJson(pieces[i].vertices)}});
  }
  return out;
}

json VectorJson(const Eigen::VectorXd& q) {
  return json(std::vector<double>(q.data(), q.data() + q.size()));
}

}  // namespace

json PoseJson(const Pose& X) {
  const Eigen::Quaterniond q(X.rotation());
  const Eigen::Vector3d p = X.translation();
  return {{"p", {p.x(), p.y(), p.z()}}, {"q", {q.x(), q.y(), q.z(), q.w()}}};
}

json PointsJson(const std::vector<Eigen::Vector3d>& points) {
  json out = json::array();
  for (const auto& v : points) {
    out.push_back(v.x());
    out.push_back(v.y());
    out.push_back(v.z());
  }
  return out;
}

json LinkPosesJson(const World& world, int r, const Eigen::VectorXd& q) {
  const int dofs = world.robot(r).num_dofs();
  if (q.size() != dofs) {
    throw InvalidArgument("q: " + std::to_string(q.size()) + " values, expected " +
                          std::to_string(dofs));
  }
  json links = json::array();
  for (const auto& X : world.LinkPoses(r, q)) links.push_back(PoseJson(X));
  return links;
}

json SceneViewJson(const World& world, const std::string& name) {
  const Scene& scene = world.scene();
  json robots = json::array();
  for (int r = 0; r < world.num_robots(); ++r) {
    const geometry::RobotModel& model = world.robot(r);
    const std::vector<Pose> poses = world.LinkPoses(r, world.home(r));
    json links = json::array();
    for (std::size_t l = 0; l < model.links().size(); ++l) {
      const geometry::Link& link = model.links()[l];
      links.push_back(
          {{"name", link.name},
           {"pose", PoseJson(poses[l])},
           {"mesh", MeshJson(link.mesh)},
           {"pieces",
            PiecesJson(world.model().robot_data(r).bounded->link_body(static_cast<int>(l)).pieces,
                       scene.robots[r].name + "/" + link.name)}});
    }
    json joints = json::array();
    for (int d = 0; d < model.num_dofs(); ++d)
      joints.push_back(model.joints()[model.joint_of_dof(d)].name);
    robots.push_back({{"name", scene.robots[r].name},
                      {"base", PoseJson(world.model().robot_data(r).X_WB)},
                      {"joints", std::move(joints)},
                      {"home", VectorJson(world.home(r))},
                      {"tool_link", model.links()[model.tool_link()].name},
                      {"links", std::move(links)}});
  }
  json objects = json::array();
  for (const ObjectSpec& o : scene.objects) {
    objects.push_back({{"name", o.name},
                       {"type", o.type},
                       {"pose", PoseJson(o.X_WO)},
                       {"mesh", MeshJson(ShapeMesh(world.type(o.type).shape))},
                       {"pieces", PiecesJson(world.model().type_body(o.type).pieces, o.name)}});
  }
  json statics = json::array();
  for (const StaticSpec& s : scene.statics) {
    const geometry::TriangleMesh mesh = ShapeMesh(s.shape);
    // The bounded model of a shape is the hull of its mesh: one piece.
    json piece =
        json::array({{{"name", s.name + "/piece_0"}, {"vertices", PointsJson(mesh.vertices)}}});
    statics.push_back({{"name", s.name},
                       {"pose", PoseJson(s.X_WS)},
                       {"mesh", MeshJson(mesh)},
                       {"pieces", piece}});
  }
  json regions = json::array();
  for (const RegionSpec& g : scene.regions) {
    regions.push_back({{"name", g.name},
                       {"pose", PoseJson(g.X_WR)},
                       {"size", {g.size.x(), g.size.y(), g.size.z()}}});
  }
  json locations = json::array();
  for (const LocationSpec& l : scene.locations)
    locations.push_back({{"name", l.name}, {"pose", PoseJson(l.X_WL)}});
  return {{"name", name},
          {"epsilon", scene.epsilon},
          {"robots", std::move(robots)},
          {"objects", std::move(objects)},
          {"statics", std::move(statics)},
          {"regions", std::move(regions)},
          {"locations", std::move(locations)}};
}

}  // namespace kaboum::tamp
