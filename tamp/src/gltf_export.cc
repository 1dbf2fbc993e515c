// The scene and plan as one glTF binary (see gltf_export.h): the document and its one
// buffer, every accessor with its own buffer view, in geometry's .glb container (GlbFile).

#include "kaboum/tamp/gltf_export.h"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "kaboum/common/error.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/tamp/trajectory_export.h"

namespace kaboum::tamp {

namespace {

using nlohmann::json;

constexpr int kFloat = 5126;
constexpr int kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
// Keyframes closer than this (s) are one keyframe (the later value wins).
constexpr double kSameTime = 1e-4;
// The largest joint rotation (rad) between keyframes: slerp between them then follows the
// joint's axis (it takes the shorter arc, which is the joint's below π).
constexpr double kMaxStep = 0.5;

class GlbBuilder {
 public:
  GlbBuilder() {
    doc_ = {{"asset", {{"version", "2.0"}, {"generator", "KABouM"}}},
            {"buffers", json::array()},
            {"bufferViews", json::array()},
            {"accessors", json::array()},
            {"nodes", json::array()},
            {"meshes", json::array()},
            {"materials", json::array()}};
  }

  json& doc() { return doc_; }

  // An accessor of `components`-float elements ("SCALAR", "VEC3", "VEC4"); with min/max
  // when `bounds` (POSITION and animation inputs need them).
  int Floats(const std::vector<float>& data, const char* type, int components, bool bounds,
             int target = 0) {
    const int view = View(data.data(), data.size() * sizeof(float), target);
    json accessor{{"bufferView", view},
                  {"componentType", kFloat},
                  {"count", data.size() / static_cast<std::size_t>(components)},
                  {"type", type}};
    if (bounds && !data.empty()) {
      std::vector<float> lo(data.begin(), data.begin() + components), hi = lo;
      for (std::size_t i = 0; i < data.size(); ++i) {
        const std::size_t c = i % static_cast<std::size_t>(components);
        lo[c] = std::min(lo[c], data[i]);
        hi[c] = std::max(hi[c], data[i]);
      }
      accessor["min"] = lo;
      accessor["max"] = hi;
    }
    return Push("accessors", std::move(accessor));
  }

  int Indices(const std::vector<std::uint32_t>& data) {
    const int view = View(data.data(), data.size() * sizeof(std::uint32_t), kElementArrayBuffer);
    return Push("accessors", {{"bufferView", view},
                              {"componentType", kUnsignedInt},
                              {"count", data.size()},
                              {"type", "SCALAR"}});
  }

  int Material(const std::string& name, const std::array<double, 4>& rgba) {
    json m{{"name", name},
           {"pbrMetallicRoughness",
            {{"baseColorFactor", rgba}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.8}}}};
    if (rgba[3] < 1) {
      m["alphaMode"] = "BLEND";
      m["doubleSided"] = true;
    }
    return Push("materials", std::move(m));
  }

  // A mesh of `mesh`'s triangles, or -1 for an empty one.
  int Mesh(const std::string& name, const geometry::TriangleMesh& mesh, int material) {
    if (mesh.triangles.empty()) return -1;
    std::vector<float> positions;
    for (const Eigen::Vector3d& v : mesh.vertices) {
      for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(v[k]));
    }
    std::vector<std::uint32_t> indices;
    for (const auto& t : mesh.triangles) indices.insert(indices.end(), t.begin(), t.end());
    const int position = Floats(positions, "VEC3", 3, true, kArrayBuffer);
    const int index = Indices(indices);
    return Push("meshes", {{"name", name},
                           {"primitives", json::array({{{"attributes", {{"POSITION", position}}},
                                                        {"indices", index},
                                                        {"material", material}}})}});
  }

  // A node with local transform X under `parent` (-1: a root).
  int Node(const std::string& name, const Pose& X, int parent, int mesh = -1) {
    const Eigen::Quaterniond q(X.rotation());
    const Eigen::Vector3d p = X.translation();
    json node{{"name", name},
              {"translation", {p.x(), p.y(), p.z()}},
              {"rotation", {q.x(), q.y(), q.z(), q.w()}}};
    if (mesh >= 0) node["mesh"] = mesh;
    const int index = Push("nodes", std::move(node));
    if (parent >= 0) doc_["nodes"][static_cast<std::size_t>(parent)]["children"].push_back(index);
    return index;
  }

  // The buffer is padded before its byteLength is set, so the length counts the padding.
  std::string Finish() {
    while (bin_.size() % 4 != 0) bin_.push_back('\0');
    doc_["buffers"].push_back({{"byteLength", bin_.size()}});
    return geometry::GlbFile(doc_.dump(), std::move(bin_));
  }

 private:
  int Push(const char* array, json value) {
    doc_[array].push_back(std::move(value));
    return static_cast<int>(doc_[array].size()) - 1;
  }

  int View(const void* data, std::size_t bytes, int target) {
    json view{{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
    if (target != 0) view["target"] = target;
    bin_.append(static_cast<const char*>(data), bytes);
    return Push("bufferViews", std::move(view));
  }

  json doc_;
  std::string bin_;
};

// Keyframes of one animated thing (a robot's q, an object's pose) along one branch.
template <typename Value>
struct Track {
  std::vector<double> times;
  std::vector<Value> values;

  explicit Track(Value initial) {
    times.push_back(0.0);
    values.push_back(std::move(initial));
  }
  // The last value kept until t.
  void Hold(double t) {
    if (t > times.back() + kSameTime) {
      times.push_back(t);
      values.push_back(values.back());
    }
  }
  void Add(double t, Value v) {
    if (t > times.back() + kSameTime) {
      times.push_back(t);
      values.push_back(std::move(v));
    } else {
      values.back() = std::move(v);
    }
  }
};

// One root-to-goal path: its action nodes in order and the outcomes that chose it.
struct Branch {
  std::vector<std::size_t> nodes;
  std::vector<std::string> outcomes;  // "observation = outcome"
};

void CollectBranches(const planner::PlanTree& plan, std::size_t node, Branch current,
                     std::size_t limit, std::vector<Branch>* out) {
  while (true) {
    const planner::PlanNode& n = plan.nodes.at(node);
    if (n.kind == planner::PlanNode::Kind::kAction) {
      current.nodes.push_back(node);
      node = n.next;
      continue;
    }
    if (n.kind == planner::PlanNode::Kind::kGoal) {
      if (out->size() >= limit) {
        throw InvalidArgument("glTF export: the plan has " + std::to_string(plan.num_leaves()) +
                              " root-to-goal paths, more than the limit of " +
                              std::to_string(limit) + " animations");
      }
      out->push_back(std::move(current));
      return;
    }
    for (const planner::PlanEdge& e : n.branches) {
      Branch next = current;
      next.outcomes.push_back(n.observation + " = " + e.outcome);
      CollectBranches(plan, e.node, std::move(next), limit, out);
    }
    return;
  }
}

std::vector<float> ToFloats(const std::vector<double>& values) {
  return {values.begin(), values.end()};
}

// q's joint-space path with keyframes no further apart than kMaxStep on any joint.
Track<Eigen::VectorXd> Densified(const Track<Eigen::VectorXd>& track) {
  Track<Eigen::VectorXd> out(track.values.front());
  for (std::size_t i = 1; i < track.times.size(); ++i) {
    const Eigen::VectorXd& a = track.values[i - 1];
    const Eigen::VectorXd& b = track.values[i];
    const double largest = (b - a).cwiseAbs().maxCoeff();
    const int pieces = std::max(1, static_cast<int>(std::ceil(largest / kMaxStep)));
    for (int k = 1; k <= pieces; ++k) {
      const double f = static_cast<double>(k) / pieces;
      out.Add(track.times[i - 1] + f * (track.times[i] - track.times[i - 1]), a + f * (b - a));
    }
  }
  return out;
}

void AppendQuaternion(const Eigen::Quaterniond& q, std::vector<float>* out) {
  // Keep consecutive keyframes on the same hemisphere (viewers that lerp need it).
  Eigen::Quaterniond r = q;
  if (out->size() >= 4) {
    const std::size_t n = out->size();
    const double dot = (*out)[n - 4] * q.x() + (*out)[n - 3] * q.y() + (*out)[n - 2] * q.z() +
                       (*out)[n - 1] * q.w();
    if (dot < 0) r.coeffs() = -q.coeffs();
  }
  for (double c : {r.x(), r.y(), r.z(), r.w()}) out->push_back(static_cast<float>(c));
}

// The scene object a motion of `action` carries, by its held type: the binding's object
// argument when its type matches, else the first argument of that type.
std::string CarriedObject(const World& world, const planner::PlanNode& action,
                          const std::string& type) {
  const Scene& scene = world.scene();
  const ActionBindingSpec* binding = scene.FindAction(action.action);
  if (binding && binding->object_arg >= 0 &&
      binding->object_arg < static_cast<int>(action.arguments.size())) {
    const ObjectSpec* o = scene.FindObject(action.arguments[binding->object_arg]);
    if (o && o->type == type) return o->name;
  }
  for (const std::string& a : action.arguments) {
    const ObjectSpec* o = scene.FindObject(a);
    if (o && o->type == type) return o->name;
  }
  return "";
}

}  // namespace

std::string PlanToGlb(const World& world, const planner::PlanTree& plan,
                      const std::vector<ReplayedAction>& replayed, const GltfOptions& options) {
  const Scene& scene = world.scene();
  GlbBuilder glb;
  const int link_material = glb.Material("link", {0.60, 0.64, 0.69, 1.0});
  const int object_material = glb.Material("object", {0.18, 0.55, 0.34, 1.0});
  const int static_material = glb.Material("static", {0.78, 0.63, 0.44, 1.0});
  const int region_material = glb.Material("region", {0.19, 0.44, 1.0, 0.15});

  // z-up (the scene) to y-up (glTF): -90° about x.
  const Pose z_up(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()));
  const int root = glb.Node("kaboum", z_up, -1);
  glb.doc()["scenes"] = json::array({{{"name", "kaboum"}, {"nodes", json::array({root})}}});
  glb.doc()["scene"] = 0;

  // link_node[r][l]: the node of robot r's link l.
  std::vector<std::vector<int>> link_node(static_cast<std::size_t>(world.num_robots()));
  for (int r = 0; r < world.num_robots(); ++r) {
    const geometry::RobotModel& model = world.robot(r);
    const std::string& name = scene.robots[r].name;
    const std::vector<Pose> poses = world.LinkPoses(r, world.home(r));
    const int robot = glb.Node(name, poses[model.root_link()], root);
    auto& nodes = link_node[r];
    nodes.assign(model.num_links(), -1);
    const auto link = [&](int l, const Pose& X, int parent) {
      const std::string link_name = name + "/" + model.links()[l].name;
      nodes[l] =
          glb.Node(link_name, X, parent, glb.Mesh(link_name, model.links()[l].mesh, link_material));
    };
    link(model.root_link(), Pose::Identity(), robot);
    for (int j : model.joint_order()) {
      const geometry::Joint& joint = model.joints()[j];
      link(joint.child_link, poses[joint.parent_link].inverse() * poses[joint.child_link],
           nodes[joint.parent_link]);
    }
  }
  std::vector<int> object_node;
  for (const ObjectSpec& o : scene.objects) {
    object_node.push_back(
        glb.Node(o.name, o.X_WO, root,
                 glb.Mesh(o.name, ShapeMesh(world.type(o.type).shape), object_material)));
  }
  for (const StaticSpec& s : scene.statics)
    glb.Node(s.name, s.X_WS, root, glb.Mesh(s.name, ShapeMesh(s.shape), static_material));
  for (const RegionSpec& g : scene.regions) {
    Shape box;
    box.size = g.size;
    glb.Node(g.name, g.X_WR, root, glb.Mesh(g.name, ShapeMesh(box), region_material));
  }
  for (const LocationSpec& l : scene.locations) glb.Node(l.name, l.X_WL, root);

  std::vector<Branch> branches;
  if (!plan.empty()) CollectBranches(plan, plan.root, {}, options.max_branches, &branches);
  std::map<std::size_t, const ReplayedAction*> motions_of;
  for (const ReplayedAction& a : replayed) motions_of.emplace(a.node, &a);

  json animations = json::array();
  for (std::size_t b = 0; b < branches.size(); ++b) {
    const Branch& branch = branches[b];
    std::vector<Track<Eigen::VectorXd>> robots;
    for (int r = 0; r < world.num_robots(); ++r) robots.emplace_back(world.home(r));
    std::vector<Track<Pose>> objects;
    for (const ObjectSpec& o : scene.objects) objects.emplace_back(o.X_WO);
    json steps = json::array();
    double t = 0;
    for (std::size_t node : branch.nodes) {
      json step{{"node", node}, {"action", plan.nodes[node].ActionText()}, {"start", t}};
      json step_motions = json::array();
      const auto found = motions_of.find(node);
      for (const Motion& m :
           found == motions_of.end() ? std::vector<Motion>{} : found->second->motions) {
        if (m.empty() || m.robot < 0) continue;
        const std::vector<double> times = WaypointTimes(world, m);
        Track<Eigen::VectorXd>& q = robots[static_cast<std::size_t>(m.robot)];
        q.Hold(t);
        std::vector<double> absolute;
        for (std::size_t i = 0; i < m.waypoints.size(); ++i) {
          absolute.push_back(t + times[i]);
          q.Add(t + times[i], m.waypoints[i]);
          // What the tool carries at waypoint i: the segment after it, else the one before.
          const std::optional<Held>* held = nullptr;
          if (i < m.held.size() && m.held[i])
            held = &m.held[i];
          else if (i > 0 && i - 1 < m.held.size() && m.held[i - 1])
            held = &m.held[i - 1];
          if (held == nullptr) continue;
          const std::string carried = CarriedObject(world, plan.nodes[node], (*held)->object_type);
          for (std::size_t o = 0; o < scene.objects.size(); ++o) {
            if (scene.objects[o].name != carried) continue;
            objects[o].Hold(t + times[i]);
            objects[o].Add(t + times[i], world.ToolPose(m.robot, m.waypoints[i]) * (*held)->X_TO);
          }
        }
        step_motions.push_back({{"robot", scene.robots[m.robot].name}, {"times", absolute}});
        t += times.back();
      }
      step["motions"] = std::move(step_motions);
      step["end"] = t;
      steps.push_back(std::move(step));
    }

    json samplers = json::array(), channels = json::array();
    const auto channel = [&](int input, int output, int node, const char* path) {
      samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
      channels.push_back(
          {{"sampler", samplers.size() - 1}, {"target", {{"node", node}, {"path", path}}}});
    };
    for (int r = 0; r < world.num_robots(); ++r) {
      robots[r].Hold(t);
      const Track<Eigen::VectorXd> q = Densified(robots[r]);
      const geometry::RobotModel& model = world.robot(r);
      std::vector<std::vector<Pose>> poses;
      for (const Eigen::VectorXd& v : q.values) poses.push_back(world.LinkPoses(r, v));
      const int input = glb.Floats(ToFloats(q.times), "SCALAR", 1, true);
      for (int j : model.joint_order()) {
        const geometry::Joint& joint = model.joints()[j];
        if (joint.type == geometry::JointType::kFixed) continue;
        std::vector<float> rotation, translation;
        for (const std::vector<Pose>& P : poses) {
          const Pose local = P[joint.parent_link].inverse() * P[joint.child_link];
          AppendQuaternion(Eigen::Quaterniond(local.rotation()), &rotation);
          for (int k = 0; k < 3; ++k)
            translation.push_back(static_cast<float>(local.translation()[k]));
        }
        const int node = link_node[r][joint.child_link];
        channel(input, glb.Floats(rotation, "VEC4", 4, false), node, "rotation");
        if (joint.type == geometry::JointType::kPrismatic)
          channel(input, glb.Floats(translation, "VEC3", 3, false), node, "translation");
      }
    }
    for (std::size_t o = 0; o < objects.size(); ++o) {
      objects[o].Hold(t);
      std::vector<float> rotation, translation;
      for (const Pose& X : objects[o].values) {
        AppendQuaternion(Eigen::Quaterniond(X.rotation()), &rotation);
        for (int k = 0; k < 3; ++k) translation.push_back(static_cast<float>(X.translation()[k]));
      }
      const int input = glb.Floats(ToFloats(objects[o].times), "SCALAR", 1, true);
      channel(input, glb.Floats(translation, "VEC3", 3, false), object_node[o], "translation");
      channel(input, glb.Floats(rotation, "VEC4", 4, false), object_node[o], "rotation");
    }
    std::string name = "branch " + std::to_string(b);
    for (std::size_t k = 0; k < branch.outcomes.size(); ++k)
      name += (k == 0 ? ": " : ", ") + branch.outcomes[k];
    animations.push_back(
        {{"name", name},
         {"samplers", std::move(samplers)},
         {"channels", std::move(channels)},
         {"extras", {{"outcomes", branch.outcomes}, {"steps", std::move(steps)}}}});
  }
  if (!animations.empty()) glb.doc()["animations"] = std::move(animations);
  return glb.Finish();
}

}  // namespace kaboum::tamp
