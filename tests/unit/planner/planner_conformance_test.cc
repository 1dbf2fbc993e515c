// Conformance: every search engine solves the same problems with validated plans and
// gives the same solvability verdicts (typed over the engines).

#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

template <SearchAlgorithm A>
struct Engine {
  static constexpr SearchAlgorithm kAlgorithm = A;
};

template <typename E>
class PlannerConformance : public ::testing::Test {
 protected:
  PlanResult Solve(const Task& task, const ExternRegistry& externs) {
    SearchOptions options;
    options.algorithm = E::kAlgorithm;
    options.time_limit = 30.0;
    return testing::PlanAndValidate(task, externs, options);
  }
  // Plans a contingent PDDL task with no externs; the plan must branch once, two leaves.
  PlanResult SolveOneBranchPddl(const char* domain, const char* problem) {
    const Task task = ParseContingentPddl(domain, "d.pddl", problem, "p.pddl");
    const ExternRegistry externs;
    PlanResult r = Solve(task, externs);
    EXPECT_EQ(r.status, PlanStatus::kSolved);
    EXPECT_EQ(r.plan.num_branches(), 1u);
    EXPECT_EQ(r.plan.num_leaves(), 2u);
    return r;
  }
};

using Engines = ::testing::Types<Engine<SearchAlgorithm::kBreadthFirst>, Engine<SearchAlgorithm::kDepthFirst>,
                                 Engine<SearchAlgorithm::kIterativeDeepening>,
                                 Engine<SearchAlgorithm::kGreedyBestFirst>, Engine<SearchAlgorithm::kAStar>>;
TYPED_TEST_SUITE(PlannerConformance, Engines);

const char* const kTinyPddlDomain = R"((define (domain lamp)
  (:predicates (on) (broken) (fixed))
  (:action look :observe (broken))
  (:action repair :precondition (broken) :effect (and (fixed) (not (broken))))
  (:action switch :precondition (not (broken)) :effect (on)))
)";
const char* const kTinyPddlProblem = R"((define (problem p) (:domain lamp)
  (:init (unknown (broken)))
  (:goal (on)))
)";

TYPED_TEST(PlannerConformance, ForceSensing) {
  // A contingent task: four validated leaves.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  const PlanResult r = this->Solve(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_leaves(), 4u);
}

TYPED_TEST(PlannerConformance, BimanualAssembly) {
  // A deterministic task with cached externs.
  const Task task = testing::LoadDomainTask("bimanual_assembly", "bimanual_assembly_problem");
  ExternRegistry externs;
  externs.RegisterPredicate("canGrasp", [](std::span<const std::string> a) {
    return a[0] == "robot1" || a[1] == "o2" || a[1] == "o3";
  });
  const PlanResult r = this->Solve(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_GE(r.plan.num_actions(), 6u);
}

TYPED_TEST(PlannerConformance, StackedFive) {
  // STACKED 5: a plan of at least the optimal 14 actions.
  const Task task = testing::StackedTask(5);
  const ExternRegistry externs;
  const PlanResult r = this->Solve(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_GE(r.plan.num_actions(), 14u);
}

TYPED_TEST(PlannerConformance, ProvesUnsolvable) {
  // With bimanual assembly's robot2 unable to grasp anything and robot1 only the pipe,
  // no gearbox can be built: every engine says so.
  const Task task = testing::LoadDomainTask("bimanual_assembly", "bimanual_assembly_problem");
  ExternRegistry externs;
  externs.RegisterPredicate("canGrasp", [](std::span<const std::string> a) {
    return a[0] == "robot1" && a[1] == "o1";
  });
  SearchOptions options;
  options.algorithm = TypeParam::kAlgorithm;
  const PlanResult r = Plan(task, externs, options);
  EXPECT_EQ(r.status, PlanStatus::kUnsolvable);
}

TYPED_TEST(PlannerConformance, TinyContingentPddl) {
  // Contingent PDDL from a fresh clone (no shared data): sense, then repair or not.
  this->SolveOneBranchPddl(kTinyPddlDomain, kTinyPddlProblem);
}

// Sensing p, then an action that forgets p: p is unknown again and no sensing action is
// left, so the fix needs p known on each branch after the shake, which is impossible.
const char* const kForgetDomain = R"(domain forget
  predicates: p, sensed, shaken, done
  action sense
    preconds: K(!sensed)
    effects: add(Kw, p), add(Kf, sensed)
  action shake
    preconds: K(sensed) & K(!shaken)
    effects: del(Kf, p), del(Kf, !p), add(Kf, shaken)
  action fixTrue
    preconds: K(p) & K(shaken)
    effects: add(Kf, done)
  action fixFalse
    preconds: K(!p) & K(shaken)
    effects: add(Kf, done)
end
)";

TYPED_TEST(PlannerConformance, ForgottenFactIsNotBranchedOn) {
  // A fact sensed earlier and then forgotten cannot be branched on again without a new
  // sensing action: every engine proves the task unsolvable.
  const Task task = ParseTask(kForgetDomain, "forget.kab",
                              "problem f1 for forget\n  init: add(Kf, !sensed), add(Kf, !shaken)\n"
                              "  goal: K(done)\nend\n",
                              "f1.kab");
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = TypeParam::kAlgorithm;
  EXPECT_EQ(Plan(task, externs, options).status, PlanStatus::kUnsolvable);
}

// The same uncertain conditional effect twice ("if ill then stain"): stain <-> ill holds
// after both, so observing the stain tells whether the patient is ill.
const char* const kStainDomain = R"((define (domain stain)
  (:predicates (ill) (stain) (a0) (a1) (a2) (done))
  (:action stain1 :precondition (a0) :effect (and (when (ill) (stain)) (a1) (not (a0))))
  (:action stain2 :precondition (a1) :effect (and (when (ill) (stain)) (a2) (not (a1))))
  (:action inspect :precondition (a2) :observe (stain))
  (:action treat :precondition (ill) :effect (done))
  (:action skip :precondition (not (ill)) :effect (done)))
)";
const char* const kStainProblem = R"((define (problem s) (:domain stain)
  (:init (a0) (unknown (ill)))
  (:goal (done)))
)";

TYPED_TEST(PlannerConformance, RepeatedConditionalEffectKeepsKnowledge) {
  // An uncertain conditional effect applied to a fact it already determines keeps the
  // clauses linking them: every engine finds the inspect-then-treat-or-skip plan.
  EXPECT_EQ(this->SolveOneBranchPddl(kStainDomain, kStainProblem).plan.depth(), 4u);
}

TYPED_TEST(PlannerConformance, ClgBenchmarks) {
  // Every engine plans every CLG benchmark and the plan validates against its hidden states
  // (shared data).
  KABOUM_REQUIRE_SHARED_DATA("contingent/clg");
  const auto dir = kaboum::testing::SharedData("contingent/clg");
  struct Case {
    std::string name, problem, hidden;
  };
  for (const Case& c : {Case{"ebtcs-10", "p.pddl", "hidden.pddl"}, Case{"medpks010", "p.pddl", ""},
                        Case{"blocks3", "p.pddl", ""}}) {
    const auto d = dir / c.name;
    const std::string hidden = c.hidden.empty() ? "" : testing::ReadText(d / c.hidden);
    const Task task = ParseContingentPddl(testing::ReadText(d / "d.pddl"), (d / "d.pddl").string(),
                                          testing::ReadText(d / c.problem), (d / c.problem).string(), hidden,
                                          (d / "hidden.pddl").string());
    const ExternRegistry externs;
    const PlanResult r = this->Solve(task, externs);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << c.name;
    const ValidationResult v = ValidatePlan(task, r.plan, externs);
    EXPECT_TRUE(v.valid) << c.name << ": " << v.error;
    EXPECT_TRUE(v.exhaustive) << c.name;
    if (!task.problem.hidden_worlds.empty()) {
      EXPECT_EQ(v.worlds_checked, task.problem.hidden_worlds.size());
    }
  }
}

}  // namespace
}  // namespace kaboum::planner
