#include "live_scenes.h"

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
    if (!loaded) throw InvalidArgument("the request's scene has no geometry");
    const tamp::World& world = *loaded->world;
    const int r = world.FindRobot(robot);
    if (r < 0) throw InvalidArgument("robot '" + robot + "': no such robot in the scene");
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

 private:
  struct Loaded {
    std::shared_ptr<const tamp::World> world;
    json scene;
  };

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
