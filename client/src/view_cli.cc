// `kaboum view DIR|scene.json`: the 3D page of a scene (and of its plan, for a scenario
// folder) served by kaboum::view::HttpServer. JSON endpoints (all GET):
//   /api/scene            robots (links posed at home: collision mesh, convex pieces),
//                         objects (mesh, pieces), statics, regions, locations
//   /api/plan             the plan tree, each action node with its robots and final joints
//   /api/step?node=N      the motions of plan node N: waypoints and link poses per waypoint,
//                         the held object's pose per waypoint
//   /api/swept?node=N     the bounding swept volume of node N's motions: per convex piece,
//                         the vertices of its polytope at both ends (their hull, no margin)
//   /api/pose?robot=R&q=a,b,..  link poses of robot R (name or index) at q
// Exit codes: kaboum::ExitCode (docs/cli.md).

#include <pthread.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "exit_guard.h"
#include "kaboum/client/cli.h"
#include "kaboum/client/client.h"
#include "kaboum/common/error.h"
#include "kaboum/planner/language.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/scene_view.h"
#include "kaboum/view/http_server.h"
#include "kaboum/view/web_dir.h"

namespace kaboum::client {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using tamp::PointsJson;
using tamp::PoseJson;

json VectorJson(const Eigen::VectorXd& q) {
  return json(std::vector<double>(q.data(), q.data() + q.size()));
}

// What `kaboum view` shows: the scene, and for a scenario folder its plan replayed.
class ViewModel {
 public:
  explicit ViewModel(const fs::path& target, bool plan) {
    const fs::path scene_path = fs::is_directory(target) ? target / "scene.json" : target;
    const fs::path dir = scene_path.parent_path();
    world_ = std::make_unique<tamp::World>(tamp::LoadScene(scene_path));
    name_ = fs::is_directory(target) ? fs::weakly_canonical(target).filename().string()
                                     : scene_path.stem().string();
    scene_ = BuildScene();
    plan_ = json{{"available", false}, {"reason", "no domain.kab / problem.kab beside the scene"}};
    if (plan && fs::exists(dir / "domain.kab") && fs::exists(dir / "problem.kab")) BuildPlan(dir);
  }

  const json& scene() const { return scene_; }
  const json& plan() const { return plan_; }

  std::optional<json> Step(std::size_t node) const {
    const auto it = actions_.find(node);
    if (it == actions_.end()) return std::nullopt;
    json motions = json::array();
    for (const tamp::Motion& m : it->second.motions)
      motions.push_back(MotionJson(m, it->second.object));
    return json{{"node", node}, {"action", it->second.text}, {"motions", std::move(motions)}};
  }

  std::optional<json> Swept(std::size_t node) const {
    const auto it = actions_.find(node);
    if (it == actions_.end()) return std::nullopt;
    std::lock_guard lock(mutex_);
    if (const auto c = swept_.find(node); c != swept_.end()) return c->second;
    json pieces = json::array();
    for (std::size_t k = 0; k < it->second.motions.size(); ++k) {
      const tamp::Motion& m = it->second.motions[k];
      const auto sweep = Sweep(*world_, m);
      const auto& links = world_->robot(m.robot).links();
      for (std::size_t i = 0; i < sweep->all.pieces.size(); ++i) {
        const geometry::SweptPiece& piece = sweep->all.pieces[i];
        std::vector<Eigen::Vector3d> points;
        for (const auto& v : piece.polytope->vertices) points.push_back(piece.X_W0 * v);
        for (const auto& v : piece.polytope->vertices) points.push_back(piece.X_W1 * v);
        const std::string link = piece.link >= 0 ? links[piece.link].name : std::string("held");
        pieces.push_back({{"name", "swept/" + std::to_string(k) + "/" + std::to_string(i)},
                          {"robot", world_->scene().robots[m.robot].name},
                          {"link", link},
                          {"margin", piece.margin},
                          {"vertices", PointsJson(points)}});
      }
    }
    json out{{"node", node}, {"action", it->second.text}, {"pieces", std::move(pieces)}};
    swept_.emplace(node, out);
    return out;
  }

  json PoseAt(const std::string& robot, const std::string& q_text) const {
    int r = world_->FindRobot(robot);
    if (r < 0 && !robot.empty() && std::all_of(robot.begin(), robot.end(), ::isdigit))
      r = std::stoi(robot);
    if (r < 0 || r >= world_->num_robots())
      throw InvalidArgument("robot '" + robot + "': no such robot");
    std::vector<double> values;
    std::stringstream in(q_text);
    std::string part;
    while (std::getline(in, part, ',')) {
      try {
        std::size_t used = 0;
        values.push_back(std::stod(part, &used));
        if (used != part.size()) throw std::invalid_argument(part);
      } catch (const std::exception&) {
        throw InvalidArgument("q: '" + part + "' is not a number");
      }
    }
    const int dofs = world_->robot(r).num_dofs();
    if (static_cast<int>(values.size()) != dofs) {
      throw InvalidArgument("q: " + std::to_string(values.size()) + " values, expected " +
                            std::to_string(dofs));
    }
    const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(values.data(), dofs);
    return {{"robot", world_->scene().robots[r].name},
            {"q", VectorJson(q)},
            {"links", tamp::LinkPosesJson(*world_, r, q)}};
  }

 private:
  struct Action {
    std::string text;
    std::string object;  // the object the action moves, "" if none
    std::vector<tamp::Motion> motions;
  };

  json BuildScene() const { return tamp::SceneViewJson(*world_, name_); }

  void BuildPlan(const fs::path& dir) {
    tamp::ScenarioOptions options;
    options.validate = false;
    const tamp::ScenarioReport report = tamp::RunScenario(dir, options);
    if (!report.solved()) {
      plan_ = json{{"available", false}, {"reason", report.no_plan_reason}};
      return;
    }
    const planner::PlanTree& tree = report.result.plan;
    const planner::Task task = planner::ParseTask(
        ReadFile((dir / "domain.kab").string()), (dir / "domain.kab").string(),
        ReadFile((dir / "problem.kab").string()), (dir / "problem.kab").string());
    std::vector<tamp::ReplayedAction> record;
    const tamp::ReplayResult replay = tamp::ReplayPlan(*world_, task, tree, &record);
    for (tamp::ReplayedAction& a : record) {
      const planner::PlanNode& node = tree.nodes[a.node];
      Action action{node.ActionText(), "", std::move(a.motions)};
      if (const auto* binding = world_->scene().FindAction(node.action);
          binding && binding->object_arg >= 0 &&
          binding->object_arg < static_cast<int>(node.arguments.size())) {
        action.object = node.arguments[binding->object_arg];
      }
      actions_.emplace(a.node, std::move(action));
    }
    json nodes = json::array();
    for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
      const planner::PlanNode& n = tree.nodes[i];
      json node{{"id", i}};
      switch (n.kind) {
        case planner::PlanNode::Kind::kAction: {
          node["kind"] = "action";
          node["text"] = n.ActionText();
          node["next"] = n.next;
          const auto it = actions_.find(i);
          json finals = json::object();
          if (it != actions_.end()) {
            for (const tamp::Motion& m : it->second.motions) {
              if (!m.empty())
                finals[world_->scene().robots[m.robot].name] = VectorJson(m.waypoints.back());
            }
            node["object"] = it->second.object;
            node["motions"] = it->second.motions.size();
          }
          node["final"] = std::move(finals);
          break;
        }
        case planner::PlanNode::Kind::kBranch: {
          node["kind"] = "branch";
          node["text"] = "? " + n.observation;
          json edges = json::array();
          for (const auto& e : n.branches)
            edges.push_back({{"outcome", e.outcome}, {"node", e.node}});
          node["branches"] = std::move(edges);
          break;
        }
        case planner::PlanNode::Kind::kGoal:
          node["kind"] = "goal";
          node["text"] = "goal";
          break;
      }
      nodes.push_back(std::move(node));
    }
    plan_ = json{{"available", true},
                 {"root", tree.root},
                 {"actions", tree.num_actions()},
                 {"branches", tree.num_leaves()},
                 {"replay_valid", replay.valid},
                 {"replay_error", replay.error},
                 {"nodes", std::move(nodes)}};
  }

  json MotionJson(const tamp::Motion& m, const std::string& object) const {
    json waypoints = json::array(), links = json::array(), held = json::array();
    for (std::size_t i = 0; i < m.waypoints.size(); ++i) {
      const Eigen::VectorXd& q = m.waypoints[i];
      waypoints.push_back(VectorJson(q));
      json poses = json::array();
      for (const auto& X : world_->LinkPoses(m.robot, q)) poses.push_back(PoseJson(X));
      links.push_back(std::move(poses));
      // The held object at waypoint i: that of the segment after it (the last: before it).
      const std::size_t segment = i < m.held.size() ? i : m.held.size() - 1;
      if (!m.held.empty() && m.held[segment]) {
        held.push_back({{"type", m.held[segment]->object_type},
                        {"object", object},
                        {"pose", PoseJson(world_->ToolPose(m.robot, q) * m.held[segment]->X_TO)}});
      } else {
        held.push_back(nullptr);
      }
    }
    return {{"robot", world_->scene().robots[m.robot].name},
            {"waypoints", std::move(waypoints)},
            {"links", std::move(links)},
            {"held", std::move(held)}};
  }

  std::unique_ptr<tamp::World> world_;
  std::string name_;
  json scene_, plan_;
  std::map<std::size_t, Action> actions_;
  mutable std::mutex mutex_;
  mutable std::map<std::size_t, json> swept_;
};

std::size_t NodeParam(const view::HttpRequest& request) {
  const std::optional<std::string> text = request.param("node");
  if (!text || text->empty() || !std::all_of(text->begin(), text->end(), ::isdigit) ||
      text->size() > 9) {
    throw InvalidArgument("node: expected a plan node index, got '" + text.value_or("") + "'");
  }
  return std::stoul(*text);
}

view::HttpReply JsonReply(const json& body) {
  return {200, "application/json; charset=utf-8", body.dump()};
}

struct ViewArgs {
  std::string target;
  std::string host = "127.0.0.1";
  int port = 8080;
  bool allow_remote = false;
  std::string web;
  bool no_plan = false;
};

}  // namespace

void AddViewCommands(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd =
      app.add_subcommand("view", "Serve the 3D view of a scene (and its plan) on a local web page");
  cmd->add_option("target", args->target,
                  "Scenario folder (scene.json, domain.kab, problem.kab) or a scene.json")
      ->required();
  cmd->add_option("--port", args->port, "TCP port (0: any free port)")->capture_default_str();
  cmd->add_option("--host", args->host, "Address to bind (loopback unless --allow-remote)")
      ->capture_default_str();
  cmd->add_flag("--allow-remote", args->allow_remote,
                "Permit a non-loopback --host (no authentication: trusted networks only)");
  cmd->add_option("--web", args->web,
                  "Folder of the page (default: found beside the executable, or KABOUM_WEB_DIR)");
  cmd->add_flag("--no-plan", args->no_plan, "Show the scene only (do not plan the scenario)");
  cmd->callback([args, exit_code] {
    *exit_code = internal::RunGuarded("kaboum view", [&] {
      view::HttpOptions options;
      options.host = args->host;
      options.port = args->port;
      options.allow_remote = args->allow_remote;
      view::CheckHttpOptions(options);  // a bad address is named before missing files
      const fs::path web = args->web.empty() ? fs::path(view::FindWebDir()) : fs::path(args->web);
      if (web.empty() || !fs::exists(web / "page" / "index.html")) {
        throw IoError(
            "the view's page (web/page/index.html) was not found" +
            (args->web.empty()
                 ? std::string(" beside the executable; pass --web DIR or set KABOUM_WEB_DIR")
                 : " in '" + args->web + "'"));
      }
      if (!fs::exists(web / "node_modules" / "three" / "build" / "three.module.min.js")) {
        throw IoError("three.js is missing under '" + (web / "node_modules").string() +
                      "': run deploy/setup.sh (npm ci in web/) and reinstall");
      }
      if (!fs::exists(args->target)) throw IoError("'" + args->target + "' does not exist");
      // Block the stop signals before any thread starts, so only sigwait below sees them.
      sigset_t stop;
      sigemptyset(&stop);
      sigaddset(&stop, SIGINT);
      sigaddset(&stop, SIGTERM);
      pthread_sigmask(SIG_BLOCK, &stop, nullptr);

      const auto model = std::make_shared<ViewModel>(args->target, !args->no_plan);
      view::HttpServer server(options);
      server.Mount("/", web / "page");
      server.Mount("/three/", web / "node_modules" / "three");
      server.Handle("/api/scene",
                    [model](const view::HttpRequest&) -> std::optional<view::HttpReply> {
                      return JsonReply(model->scene());
                    });
      server.Handle("/api/plan",
                    [model](const view::HttpRequest&) -> std::optional<view::HttpReply> {
                      return JsonReply(model->plan());
                    });
      server.Handle("/api/step",
                    [model](const view::HttpRequest& r) -> std::optional<view::HttpReply> {
                      const auto step = model->Step(NodeParam(r));
                      if (!step) return std::nullopt;
                      return JsonReply(*step);
                    });
      server.Handle("/api/swept",
                    [model](const view::HttpRequest& r) -> std::optional<view::HttpReply> {
                      const auto swept = model->Swept(NodeParam(r));
                      if (!swept) return std::nullopt;
                      return JsonReply(*swept);
                    });
      server.Handle("/api/pose",
                    [model](const view::HttpRequest& r) -> std::optional<view::HttpReply> {
                      return JsonReply(
                          model->PoseAt(r.param("robot").value_or(""), r.param("q").value_or("")));
                    });
      const int port = server.Start();
      const std::string host =
          args->host.find(':') != std::string::npos ? "[" + args->host + "]" : args->host;
      std::cout << "kaboum view: serving http://" << host << ":" << port << "/ (Ctrl-C to stop)"
                << std::endl;
      int signal = 0;
      sigwait(&stop, &signal);
      server.Stop();
      return ToInt(ExitCode::kSuccess);
    });
  });
}

}  // namespace kaboum::client
