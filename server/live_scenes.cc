#include "live_scenes.h"

#include <algorithm>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "kaboum/common/error.h"
#include "kaboum/tamp/scene_view.h"

namespace kaboum::server {

namespace {

using nlohmann::json;

// Drawn scenes kept (each holds its World, shared with the store).
constexpr std::size_t kKeptScenes = 4;

class DaemonLiveScenes final : public view::LiveScenes {
 public:
  explicit DaemonLiveScenes(SceneStore& scenes) : scenes_(scenes) {}

  std::optional<json> Scene(const std::string& document) override {
    const std::shared_ptr<const Loaded> loaded = Load(document);
    if (!loaded) return std::nullopt;
    return loaded->scene;
  }

  json LinkPoses(const std::string& document, const std::string& robot,
                 const json& positions) override {
    const std::shared_ptr<const Loaded> loaded = Load(document);
    const int r = RobotOf(loaded.get(), robot);
    const tamp::World& world = *loaded->world;
    json out = json::array();
    for (const json& q : positions) {
      if (!q.is_array()) throw InvalidArgument("a position is " + q.dump() + ", expected an array");
      const std::vector<double> values = q.get<std::vector<double>>();
      out.push_back(
          tamp::LinkPosesJson(world, r,
                              Eigen::Map<const Eigen::VectorXd>(
                                  values.data(), static_cast<Eigen::Index>(values.size()))));
    }
    return out;
  }

  json HeldPoses(const std::string& document, const std::string& robot, const json& positions,
                 const json& held) override {
    const std::shared_ptr<const Loaded> loaded = Load(document);
    const int r = RobotOf(loaded.get(), robot);
    const tamp::World& world = *loaded->world;
    json out = json::array();
    for (std::size_t i = 0; i < positions.size(); ++i) out.push_back(nullptr);
    for (const json& run : held) {
      const std::size_t from = run.value("from", std::size_t{0});
      const std::size_t to = std::min(run.value("to", std::size_t{0}), positions.size() - 1);
      const tamp::Pose X_TO = PoseFromJson(run.at("X_TO"));
      for (std::size_t k = from; k <= to && k < positions.size(); ++k) {
        const std::vector<double> values = positions[k].get<std::vector<double>>();
        const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(
            values.data(), static_cast<Eigen::Index>(values.size()));
        if (q.size() != world.robot(r).num_dofs()) {
          throw InvalidArgument("a position has " + std::to_string(q.size()) +
                                " values, expected " + std::to_string(world.robot(r).num_dofs()));
        }
        out[k] = {{"object", run.value("object", "")},
                  {"type", run.value("type", "")},
                  {"pose", tamp::PoseJson(world.ToolPose(r, q) * X_TO)}};
      }
    }
    return out;
  }

 private:
  // POSE {"p": [x, y, z], "q": [x, y, z, w]} (tamp/scene_view.h) as a Pose.
  static tamp::Pose PoseFromJson(const json& j) {
    const std::vector<double> p = j.at("p").get<std::vector<double>>();
    const std::vector<double> q = j.at("q").get<std::vector<double>>();
    if (p.size() != 3 || q.size() != 4)
      throw InvalidArgument("a pose is " + j.dump() + ", expected {p: [3], q: [4]}");
    tamp::Pose X = tamp::Pose::Identity();
    X.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
    X.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
    return X;
  }

  struct Loaded {
    std::shared_ptr<const tamp::World> world;
    json scene;
  };

  // Robot `robot`'s index in `loaded` (null: a scene without geometry). Throws
  // InvalidArgument for a scene without geometry or an unknown robot.
  static int RobotOf(const Loaded* loaded, const std::string& robot) {
    if (!loaded) throw InvalidArgument("the request's scene has no geometry");
    const int r = loaded->world->FindRobot(robot);
    if (r < 0) throw InvalidArgument("robot '" + robot + "': no such robot in the scene");
    return r;
  }

  // The drawn scene of `document`, nullptr for a scene without geometry (a fact table). The
  // World comes from the daemon's store, which preprocessed it for the request's planning.
  std::shared_ptr<const Loaded> Load(const std::string& document) {
    {
      std::lock_guard lock(mutex_);
      if (const auto it = loaded_.find(document); it != loaded_.end()) return it->second;
    }
    const SceneLookup lookup = scenes_.Get(document);
    std::shared_ptr<const Loaded> out;
    if (lookup.scene->kind == "tamp" && lookup.scene->world) {
      auto made = std::make_shared<Loaded>();
      made->world = lookup.scene->world;
      made->scene = tamp::SceneViewJson(*made->world, lookup.scene->name);
      out = std::move(made);
    }
    std::lock_guard lock(mutex_);
    if (!loaded_.count(document)) {
      if (order_.size() >= kKeptScenes) {
        loaded_.erase(order_.front());
        order_.pop_front();
      }
      order_.push_back(document);
      loaded_[document] = out;
    }
    return out;
  }

  SceneStore& scenes_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const Loaded>> loaded_;
  std::deque<std::string> order_;
};

}  // namespace

std::shared_ptr<view::LiveScenes> MakeLiveScenes(SceneStore& scenes) {
  return std::make_shared<DaemonLiveScenes>(scenes);
}

}  // namespace kaboum::server
