// The conformance problems (tests/unit/planner/planner_conformance_test.cc) timed per
// search engine: FORCE SENSING 2, the CLG benchmarks ebtcs-10, medpks010 and blocks3
// (shared data; skipped when absent) and the tiny lamp task. Counters: expansions,
// generated states, plan actions / leaves / depth, and whether the plan validated against
// every world (hidden states or enumeration). Every engine is measured in the same run,
// so the blind engines' figures are the baseline of the heuristic ones.
// KABOUM_BENCH_SMOKE=1 (ctest) runs only the fresh-clone problems.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>

#include "kaboum/planner/planner.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::planner;

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

Task ClgTask(const std::string& name) {
  const auto d = kaboum::testing::SharedData("contingent/clg") / name;
  const auto hidden = d / "hidden.pddl";
  return ParseContingentPddl(ReadText(d / "d.pddl"), (d / "d.pddl").string(), ReadText(d / "p.pddl"),
                             (d / "p.pddl").string(),
                             std::filesystem::exists(hidden) ? ReadText(hidden) : std::string(),
                             hidden.string());
}

Task ForceSensingTask() {
  const auto dir = kaboum::testing::SourceDir() / "data" / "domains";
  return LoadTask((dir / "force_sensing.kab").string(), (dir / "force_sensing_2.kab").string());
}

Task LampTask() {
  return ParseContingentPddl(R"((define (domain lamp)
  (:predicates (on) (broken) (fixed))
  (:action look :observe (broken))
  (:action repair :precondition (broken) :effect (and (fixed) (not (broken))))
  (:action switch :precondition (not (broken)) :effect (on))))",
                             "lamp.pddl", R"((define (problem p) (:domain lamp)
  (:init (unknown (broken))) (:goal (on))))",
                             "p.pddl");
}

void Run(benchmark::State& state, const std::function<Task()>& make, SearchAlgorithm algorithm) {
  const Task task = make();
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = algorithm;
  options.time_limit = 60.0;
  PlanResult r;
  for (auto _ : state) {
    r = Plan(task, externs, options);
    benchmark::DoNotOptimize(r.status);
  }
  state.counters["expansions"] = static_cast<double>(r.statistics.expansions);
  state.counters["generated"] = static_cast<double>(r.statistics.generated);
  state.counters["search_s"] = r.statistics.seconds;
  if (r.status != PlanStatus::kSolved) {
    state.SkipWithError(std::string(ToString(r.status)).c_str());
    return;
  }
  const ValidationResult v = ValidatePlan(task, r.plan, externs);
  if (!v.valid) state.SkipWithError(("invalid plan: " + v.error).c_str());
  state.counters["actions"] = static_cast<double>(r.plan.num_actions());
  state.counters["leaves"] = static_cast<double>(r.plan.num_leaves());
  state.counters["depth"] = static_cast<double>(r.plan.depth());
  state.counters["worlds"] = static_cast<double>(v.worlds_checked);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const bool smoke = std::getenv("KABOUM_BENCH_SMOKE") != nullptr;
  const bool clg = !smoke && !kaboum::testing::SharedData("contingent/clg").empty();
  struct Problem {
    std::string name;
    std::function<Task()> make;
    bool run;
  };
  const Problem problems[] = {
      {"lamp", LampTask, true},
      {"force_sensing_2", ForceSensingTask, true},
      {"ebtcs-10", [] { return ClgTask("ebtcs-10"); }, clg},
      {"medpks010", [] { return ClgTask("medpks010"); }, clg},
      {"blocks3", [] { return ClgTask("blocks3"); }, clg},
  };
  for (const Problem& p : problems) {
    if (!p.run) continue;
    for (SearchAlgorithm a : {SearchAlgorithm::kBreadthFirst, SearchAlgorithm::kDepthFirst,
                              SearchAlgorithm::kIterativeDeepening, SearchAlgorithm::kGreedyBestFirst,
                              SearchAlgorithm::kAStar}) {
      const std::string name = "BM_Conformance/" + p.name + "/" + std::string(ToString(a));
      benchmark::RegisterBenchmark(name.c_str(), Run, p.make, a)->Unit(benchmark::kMillisecond);
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
