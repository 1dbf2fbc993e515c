#include "kaboum/drivers/executor_service.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <thread>

#include "kaboum/drivers/simulated_driver.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/plan_tree.h"

namespace kaboum::drivers {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

json World() {
  return json::parse(R"J({
    "robots": {"left": {"joints": [0, 0], "max_velocity": [1, 1], "max_acceleration": [2, 2],
                        "configs": {"loc0": [0.5, 0.2], "dw": [1.0, -0.3]}}},
    "locations": {"loc0": [0.5, 0.0, 0.8], "dw": [0.0, 1.0, 0.8]},
    "objects": {"b0": "loc0"}})J");
}

// A driver of the test's own: the simulator underneath, but it records the steps it is
// told to run and says it ran them in its report of the world.
class RecordingDriver final : public Driver {
 public:
  RecordingDriver(const json& world, std::vector<std::string>* steps)
      : sim_(world, json::object(), {0.0, 100.0}), steps_(steps) {}
  DriverResult Start() override { return sim_.Start(); }
  DriverResult BeginStep(const std::string& label) override {
    steps_->push_back(label);
    return sim_.BeginStep(label);
  }
  void Stop() override { sim_.Stop(); }
  DriverState ReadState() const override { return sim_.ReadState(); }
  DriverResult ExecuteTrajectory(const std::string& robot, const QuinticTrajectory& trajectory,
                                 const std::string& target, const ProgressFn& progress,
                                 const StopFn& should_stop) override {
    return sim_.ExecuteTrajectory(robot, trajectory, target, progress, should_stop);
  }
  DriverResult Gripper(const std::string& robot, bool close, const std::string& object) override {
    return sim_.Gripper(robot, close, object);
  }
  SenseResult Sense(const std::string& literal) override { return sim_.Sense(literal); }
  std::optional<std::vector<double>> ConfigAt(const std::string& robot,
                                              const std::string& location) const override {
    return sim_.ConfigAt(robot, location);
  }
  JointLimits Limits(const std::string& robot) const override { return sim_.Limits(robot); }
  json WorldJson() const override {
    json w = sim_.WorldJson();
    w["driver"] = "recording";
    return w;
  }

 private:
  SimulatedDriver sim_;
  std::vector<std::string>* steps_;
};

// The executor runs a request on the driver its options' factory makes, from the world of
// the request's execution context, and reports that driver's world at the end.
TEST(RunExecutor, RunsTheDriverItsFactoryMakes) {
  ExecutorOptions options;
  options.dds.domain_id = static_cast<std::uint32_t>(100 + ::getpid() % 99);
  options.dds.xml = protocol::LoopbackXml("unit-exec-" + std::to_string(::getpid()));
  options.branch_timeout = 5s;
  std::vector<std::string> steps;  // written by the executor's thread until it stops
  json factory_world;
  options.make_driver = [&](const json& world, const ExecutorOptions&) -> std::unique_ptr<Driver> {
    factory_world = world;
    return std::make_unique<RecordingDriver>(world, &steps);
  };
  std::atomic<bool> stop{false};
  std::thread executor([&] { RunExecutor(options, stop); });

  protocol::Participant participant(options.dds);
  protocol::Writer<protocol::PlanBranch> branches(participant);
  protocol::Reader<protocol::ExecutionStatus> statuses(participant);
  ASSERT_TRUE(branches.WaitForReaders(1, 10s));
  const json tree = json::parse(R"J({"id":"n0","kind":"action","action":"pickUp",
    "args":["b0","left","loc0"],"next":{"id":"n1","kind":"goal"}})J");
  const json actions = {
      {"pickUp", {{"robot", "$2"}, {"move_to", "$3"}, {"grip", "close"}, {"object", "$1"}}}};
  protocol::PlanBranch b;
  b.client_id = "c";
  b.request_id = "r";
  b.source = "test";
  b.branch_json = protocol::SplitIntoBranches(tree)[0].dump();
  b.context_json = json{{"world", World()}, {"actions", actions}}.dump();
  branches.Write(b);

  protocol::ExecutionStatus end;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (end.node_id.empty() && std::chrono::steady_clock::now() < deadline) {
    for (const auto& s : statuses.Take(256)) {
      if (s.node_id == "__end__") end = s;
    }
    statuses.WaitForData(50ms);
  }
  stop = true;
  executor.join();
  ASSERT_EQ(end.node_id, "__end__") << "no end of execution reported";
  EXPECT_EQ(end.state, protocol::StepState::kSucceeded) << end.message;
  EXPECT_EQ(json::parse(end.world_json)["driver"], "recording");
  EXPECT_EQ(factory_world, World());
  EXPECT_EQ(steps, std::vector<std::string>{"pickUp(b0,left,loc0)"});
}

}  // namespace
}  // namespace kaboum::drivers
