#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "kaboum/client/client.h"
#include "kaboum/common/error.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/tamp/scene.h"

namespace kaboum::client {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

std::optional<DemoScenario> FindDemoScenario(const std::string& name, const std::string& data_dir) {
  const fs::path d = data_dir;
  DemoScenario s;
  s.name = name;
  if (name == "bartender") {
    s = {name, d / "demo/bartender.kab", d / "domains/bartender_2.kab",
         d / "demo/bartender.scene.json", d / "demo/bartender.hidden.json"};
  } else if (name == "force_sensing") {
    s = {name, d / "domains/force_sensing.kab", d / "domains/force_sensing_2.kab",
         d / "demo/force_sensing.scene.json", d / "demo/force_sensing.hidden.json"};
  } else if (name == "remove_5") {
    s = {name, d / "domains/remove_n.kab", d / "demo/remove_5.kab", d / "demo/remove_5.scene.json",
         d / "demo/remove_5.hidden.json"};
  } else {
    return std::nullopt;
  }
  for (const auto* f : {&s.domain, &s.problem, &s.scene, &s.hidden}) {
    if (!fs::exists(*f)) throw IoError("demo scenario " + name + ": missing file '" + *f + "'");
  }
  return s;
}

std::string TampSceneDocument(const std::string& dir, const std::string& scene_text) {
  return json{{"format", "kaboum-tamp-scene/1"}, {"dir", dir}, {"scene", scene_text}}.dump();
}

std::string SceneDocumentFor(const std::string& path, const std::string& tamp_dir) {
  std::error_code ec;
  const fs::path file = fs::is_directory(path, ec) ? fs::path(path) / "scene.json" : fs::path(path);
  std::string text = ReadFile(file.string());
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object() || doc.value("format", "") != "kaboum-scene/1") return text;
  const std::string dir =
      !tamp_dir.empty()
          ? tamp_dir
          : fs::weakly_canonical(fs::absolute(file), ec).parent_path().filename().string();
  return TampSceneDocument(dir, text);
}

std::string FindScenariosDir(const std::string& data_dir) {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("KABOUM_SCENARIOS_DIR"); env && *env)
    candidates.emplace_back(env);
  if (!data_dir.empty()) candidates.push_back(fs::path(data_dir).parent_path() / "scenarios");
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::exists(c / "bartender" / "scene.json", ec)) return fs::weakly_canonical(c, ec).string();
  }
  return "";
}

std::optional<DemoScenario> FindTampDemoScenario(const std::string& name,
                                                 const std::string& data_dir) {
  if (name != "bartender") return std::nullopt;
  const std::string root = FindScenariosDir(data_dir);
  if (root.empty()) {
    throw IoError("demo scenario " + name + ": no scenarios folder (set KABOUM_SCENARIOS_DIR)");
  }
  const fs::path dir = fs::path(root) / name;
  DemoScenario s{name,
                 (dir / "domain.kab").string(),
                 (dir / "problem.kab").string(),
                 (dir / "scene.json").string(),
                 (fs::path(data_dir) / "demo" / (name + "_tamp.hidden.json")).string(),
                 name,
                 root};
  for (const auto* f : {&s.domain, &s.problem, &s.scene, &s.hidden}) {
    if (!fs::exists(*f)) throw IoError("demo scenario " + name + ": missing file '" + *f + "'");
  }
  return s;
}

Submission DemoSubmission(const DemoScenario& s, const std::string& options_json) {
  Submission sub;
  sub.domain = ReadFile(s.domain);
  sub.problem = ReadFile(s.problem);
  sub.scene_inline =
      s.tamp_dir.empty() ? ReadFile(s.scene) : TampSceneDocument(s.tamp_dir, ReadFile(s.scene));
  sub.options_json = options_json;
  return sub;
}

std::optional<DemoScenario> FindFolderDemoScenario(const std::string& dir,
                                                   const std::string& hidden_world) {
  std::error_code ec;
  const fs::path d = fs::weakly_canonical(fs::absolute(dir), ec);
  if (ec || !fs::is_directory(d)) return std::nullopt;
  DemoScenario s;
  s.name = d.filename().string();
  s.domain = (d / "domain.kab").string();
  s.problem = (d / "problem.kab").string();
  s.scene = (d / "scene.json").string();
  s.hidden = hidden_world.empty() && fs::exists(d / "hidden.json") ? (d / "hidden.json").string()
                                                                   : hidden_world;
  s.tamp_dir = s.name;
  s.scene_root = d.parent_path().string();
  for (const auto* f : {&s.domain, &s.problem, &s.scene}) {
    if (!fs::exists(*f))
      throw IoError("scenario folder " + d.string() + ": missing file '" + *f + "'");
  }
  if (!s.hidden.empty() && !fs::exists(s.hidden))
    throw IoError("hidden world '" + s.hidden + "' does not exist");
  return s;
}

int RunDemo(const DemoOptions& options, std::ostream& out) {
  const std::string data = FindDataDir();
  if (data.empty()) {
    out << "kaboum demo: cannot find the data folder (data/demo); run from the repository or "
           "set KABOUM_DATA_DIR\n";
    return 2;
  }
  std::optional<DemoScenario> scenario;
  try {
    std::error_code ec;
    if (fs::is_directory(options.scenario, ec)) {
      scenario = FindFolderDemoScenario(options.scenario, options.hidden_world);
      // A built-in scenario's folder without its own hidden world: the built-in one.
      if (scenario && scenario->hidden.empty()) {
        if (const auto builtin = FindTampDemoScenario(scenario->name, data))
          scenario->hidden = builtin->hidden;
      }
    }
    if (!scenario && !options.facts) scenario = FindTampDemoScenario(options.scenario, data);
    if (!scenario) scenario = FindDemoScenario(options.scenario, data);
    if (scenario && !options.hidden_world.empty()) {
      if (!fs::exists(options.hidden_world))
        throw IoError("hidden world '" + options.hidden_world + "' does not exist");
      scenario->hidden = options.hidden_world;
    }
  } catch (const Error& e) {
    out << "kaboum demo: " << e.what() << "\n";
    return 2;
  }
  if (!scenario) {
    out << "kaboum demo: unknown scenario '" << options.scenario
        << "', expected a scenario folder (domain.kab, problem.kab, scene.json), bartender, "
           "force_sensing or remove_5\n";
    return 2;
  }
  const std::string daemon_bin = FindSibling("kaboumd");
  const std::string exec_bin = FindSibling("kaboum-exec");
  if (daemon_bin.empty() || exec_bin.empty()) {
    out << "kaboum demo: kaboumd or kaboum-exec not found next to kaboum; build them "
           "(cmake --build --preset release --target kaboumd kaboum-exec)\n";
    return 2;
  }
  std::string tmpl = (fs::temp_directory_path() / "kaboum-demo-XXXXXX").string();
  const fs::path work = ::mkdtemp(tmpl.data());
  const int pid = static_cast<int>(::getpid());
  const std::uint32_t domain = 100 + static_cast<std::uint32_t>(pid % 120);
  const std::string tag = "kaboum-demo-" + std::to_string(pid);
  const std::vector<std::string> env = {"KABOUM_DDS_DOMAIN=" + std::to_string(domain),
                                        "KABOUM_DDS_TAG=" + tag, "KABOUM_DDS_XML="};
  std::ostringstream ts;
  ts << options.time_scale;
  out << "KABouM demo: " << options.scenario << " on the simulated robot"
      << (scenario->tamp_dir.empty() ? " (fact-table scene)"
                                     : " (real geometry: scenarios/" + scenario->tamp_dir + ")")
      << "\n"
      << "  DDS: loopback only, private domain " << domain << ", discovery tag " << tag << "\n"
      << "  logs: " << work.string() << "\n";
  int code = 1;
  bool keep = options.keep_logs;
  {
    std::vector<std::string> daemon_argv = {daemon_bin, "--state-dir", (work / "state").string()};
    if (!scenario->scene_root.empty()) {
      daemon_argv.insert(daemon_argv.end(), {"--scene-root", scenario->scene_root});
      // A scene's robot may resolve to a URDF elsewhere (a "prefer" entry): its package's
      // parent becomes a root too (the daemon confines URDFs to its roots).
      if (!scenario->tamp_dir.empty()) {
        for (const auto& robot : tamp::LoadScene(scenario->scene).robots) {
          const fs::path root =
              fs::weakly_canonical(robot.urdf).parent_path().parent_path().parent_path();
          const auto rel = root.lexically_relative(scenario->scene_root);
          if (rel.empty() || *rel.begin() == "..")
            daemon_argv.insert(daemon_argv.end(), {"--scene-root", root.string()});
        }
      }
    }
    ChildProcess daemon(daemon_argv, env, (work / "kaboumd.log").string());
    std::vector<std::string> executor_argv = {exec_bin, "--time-scale", ts.str()};
    if (!scenario->hidden.empty())
      executor_argv.insert(executor_argv.end(), {"--hidden-world", scenario->hidden});
    ChildProcess executor(executor_argv, env, (work / "kaboum-exec.log").string());
    out << "  started kaboumd (pid " << daemon.pid() << ") and kaboum-exec (pid " << executor.pid()
        << ")\n";
    try {
      ClientOptions co;
      co.dds.domain_id = domain;
      co.dds.xml = protocol::LoopbackXml(tag, protocol::DdsRole::kClient);
      co.client_id = "demo-" + std::to_string(pid);
      Client client(co);
      if (!client.WaitForDaemon(20s)) {
        out << "kaboum demo: kaboumd did not come up; see " << (work / "kaboumd.log").string()
            << "\n";
        return 2;
      }
      const Submission sub = DemoSubmission(*scenario, json{{"time_limit_s", 60}}.dump());
      const std::string id = client.Submit(sub);
      out << "  submitted " << fs::path(scenario->domain).filename().string() << " + "
          << fs::path(scenario->problem).filename().string() << " as " << client.client_id() << "/"
          << id << "\n\n";
      ProgressPrinter printer(out, ::isatty(STDOUT_FILENO) != 0);
      const auto result =
          client.Watch(id, printer.callbacks(),
                       std::chrono::milliseconds(static_cast<long>(options.timeout_s * 1000)));
      printer.Summary(result);
      code = ExitCodeFor(result);
      out << (code == 0 ? "Goal verified by kaboumd in the executed world\n" : "");
      if (result.timed_out) {
        out << "kaboum demo: timed out after " << options.timeout_s << " s\n";
        code = 1;
      }
      // Success is kaboumd's: it checks the task's goal in the world the executor reports.
      auto end = result.steps.find("__end__");
      if (end != result.steps.end() && !end->second.world_json.empty()) {
        const json world = json::parse(end->second.world_json);
        out << "\nFinal simulated world:\n";
        const json regions = world.value("regions", json::object());
        for (const auto& [region, objects] : regions.items()) {
          out << "  region " << region << ": " << objects.dump() << "\n";
        }
      }
      if (options.json) out << WatchResultToJson(result).dump(2) << "\n";
    } catch (const std::exception& e) {
      out << "kaboum demo: error: " << e.what() << "\n";
      code = 1;
    }
    executor.Stop(SIGTERM, 5s);
    daemon.Stop(SIGTERM, 5s);
  }
  if (code != 0) keep = true;
  if (!keep) {
    std::error_code ec;
    fs::remove_all(work, ec);
  } else {
    out << "logs kept in " << work.string() << "\n";
  }
  out << (code == 0 ? "demo: success\n" : "demo: FAILED\n");
  return code;
}

}  // namespace kaboum::client
