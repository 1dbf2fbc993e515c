// Replanning: progressing a task's knowledge through an executed plan prefix (ProgressTask)
// and planning from there. Oracle: a simulated world that executes the plan with a cursor;
// every new plan is validated against the worlds consistent with the progressed knowledge
// and replayed in the simulated world.

#include <map>

#include <gmock/gmock.h>

#include "kaboum/planner/replan.h"
#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

// Follows `plan` in a world that answers observations from `truth` for up to `max_actions`
// actions (or to the goal), recording the executed steps.
std::vector<ExecutedStep> Execute(const PlanTree& plan, const std::map<std::string, std::string>& truth,
                                  std::size_t max_actions, bool* reached_goal) {
  std::vector<ExecutedStep> steps;
  PlanCursor cursor(plan);
  std::size_t actions = 0;
  while (!cursor.done() && actions < max_actions) {
    const PlanNode& n = cursor.current();
    if (n.kind == PlanNode::Kind::kAction) {
      steps.push_back(ExecutedStep::Action(n.action, n.arguments));
      cursor.Next();
      ++actions;
    } else {
      const std::string outcome = truth.at(n.observation);
      steps.push_back(ExecutedStep::Observation(n.observation, outcome));
      cursor.Next(outcome);
    }
  }
  *reached_goal = cursor.done();
  return steps;
}

// Plans `task` and checks the plan is valid for every world consistent with its knowledge.
PlanResult PlanValid(const Task& task, const ExternRegistry& externs) {
  const PlanResult r = testing::PlanAndValidate(task, externs);
  EXPECT_EQ(r.status, PlanStatus::kSolved);
  if (r.status == PlanStatus::kSolved) {
    const ValidationResult v = ValidatePlan(task, r.plan, externs);
    EXPECT_TRUE(v.valid) << v.error;
  }
  return r;
}

const std::map<std::string, std::string> kSpillableFirst = {{"isSpillable(bottle0)", "true"},
                                                            {"isSpillable(bottle1)", "false"}};

TEST(PlannerReplan, ReplanFromEveryPrefixReachesTheGoal) {
  // After any executed prefix of the FORCE SENSING plan, the replanned plan is valid from
  // the progressed knowledge and, executed on in the same world, reaches the goal.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  const PlanResult first = PlanValid(task, externs);
  ASSERT_EQ(first.status, PlanStatus::kSolved);
  for (std::size_t k = 0; k <= first.plan.depth(); ++k) {
    bool done = false;
    const std::vector<ExecutedStep> prefix = Execute(first.plan, kSpillableFirst, k, &done);
    const ProgressResult progressed = ProgressTask(task, prefix, externs);
    EXPECT_TRUE(progressed.revised.empty());
    const PlanResult again = PlanValid(progressed.task, externs);
    ASSERT_EQ(again.status, PlanStatus::kSolved) << "prefix of " << k << " actions";
    if (done) {
      EXPECT_EQ(again.plan.num_actions(), 0u);
    }
    bool finished = false;
    Execute(again.plan, kSpillableFirst, 1000, &finished);
    EXPECT_TRUE(finished) << "prefix of " << k << " actions";
  }
}

TEST(PlannerReplan, SensedFactsAreNotSensedAgain) {
  // Once bottle0 was weighed and found spillable, the new plan branches only on bottle1.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  const std::vector<ExecutedStep> prefix = {ExecutedStep::Action("grasp", {"bottle0"}),
                                            ExecutedStep::Action("senseWeight", {"bottle0"}),
                                            ExecutedStep::Observation("isSpillable(bottle0)", "true")};
  const ProgressResult progressed = ProgressTask(task, prefix, externs);
  const PlanResult r = PlanValid(progressed.task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_branches(), 1u);
  EXPECT_EQ(r.plan.num_leaves(), 2u);
  EXPECT_EQ(r.plan.nodes[r.plan.root].action, "transferUpright");
}

TEST(PlannerReplan, PendingObservationBranchesFirst) {
  // A prefix that ends right after a sensing action, before its outcome is known: the new
  // plan starts with the branch on that observation.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  const std::vector<ExecutedStep> prefix = {ExecutedStep::Action("grasp", {"bottle1"}),
                                            ExecutedStep::Action("senseWeight", {"bottle1"})};
  const PlanResult r = PlanValid(ProgressTask(task, prefix, externs).task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.nodes[r.plan.root].kind, PlanNode::Kind::kBranch);
  EXPECT_EQ(r.plan.nodes[r.plan.root].observation, "isSpillable(bottle1)");
}

TEST(PlannerReplan, UnexpectedObservationRevisesKnowledge) {
  // The executor reports an outcome that contradicts a known fact: the world wins, the
  // step is reported as a revision, and planning goes on from the corrected knowledge.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  const std::vector<ExecutedStep> prefix = {ExecutedStep::Observation("isRemoved(bottle1)", "true")};
  const ProgressResult progressed = ProgressTask(task, prefix, externs);
  ASSERT_EQ(progressed.revised, std::vector<std::size_t>{0});
  const PlanResult r = PlanValid(progressed.task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  for (const PlanNode& n : r.plan.nodes)
    if (n.kind == PlanNode::Kind::kAction) {
      EXPECT_EQ(n.arguments, std::vector<std::string>{"bottle0"});
    }
}

TEST(PlannerReplan, KxAndClausesSurviveProgression) {
  // Contingent PDDL knowledge (a oneof group, clauses from uncertain effects) is carried
  // into the progressed task: after one package is known safe the plan only tries the two
  // others; after an uncertain effect and its sensing action the plan just branches.
  const char* const domain = R"((define (domain bomb)
  (:predicates (in ?p) (defused))
  (:constants p0 p1 p2)
  (:action sense :parameters (?p) :observe (in ?p))
  (:action dunk :parameters (?p) :precondition (in ?p) :effect (defused)))
)";
  const char* const problem = R"((define (problem b) (:domain bomb)
  (:init (unknown (in p0)) (unknown (in p1)) (unknown (in p2)) (oneof (in p0) (in p1) (in p2)))
  (:goal (defused)))
)";
  const Task task = ParseContingentPddl(domain, "bomb.pddl", problem, "b.pddl");
  const ExternRegistry externs;
  const std::vector<ExecutedStep> prefix = {ExecutedStep::Action("sense", {"p0"}),
                                            ExecutedStep::Observation("in(p0)", "false")};
  const PlanResult r = PlanValid(ProgressTask(task, prefix, externs).task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_leaves(), 2u);  // p1 or (then known) p2
  EXPECT_EQ(r.plan.num_branches(), 1u);

  // Clauses: after "if ill then stain" the stain tells whether the patient is ill, so
  // the progressed task is solved by inspecting it.
  const char* const stain_domain = R"((define (domain stain)
  (:predicates (ill) (stain) (done))
  (:action paint :effect (when (ill) (stain)))
  (:action inspect :observe (stain))
  (:action treat :precondition (ill) :effect (done))
  (:action skip :precondition (not (ill)) :effect (done)))
)";
  const char* const stain_problem = R"((define (problem s) (:domain stain)
  (:init (unknown (ill))) (:goal (done)))
)";
  const Task stain = ParseContingentPddl(stain_domain, "stain.pddl", stain_problem, "s.pddl");
  const std::vector<ExecutedStep> painted = {ExecutedStep::Action("paint", {}),
                                             ExecutedStep::Action("inspect", {})};
  const ProgressResult p = ProgressTask(stain, painted, externs);
  EXPECT_FALSE(p.task.problem.clauses.empty());
  const PlanResult s = PlanValid(p.task, externs);
  ASSERT_EQ(s.status, PlanStatus::kSolved);
  EXPECT_EQ(s.plan.nodes[s.plan.root].kind, PlanNode::Kind::kBranch);
  EXPECT_EQ(s.plan.num_actions(), 2u);  // treat | skip
}

TEST(PlannerReplan, BadStepsNameTheStep) {
  // Unknown actions, objects, wrong arities, inapplicable actions and bad outcomes are
  // InvalidArgument naming the step.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  const auto error = [&](std::vector<ExecutedStep> steps) {
    try {
      ProgressTask(task, steps, externs);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(error({ExecutedStep::Action("fly", {})}), ::testing::HasSubstr("step 0 'fly()': unknown action"));
  EXPECT_THAT(error({ExecutedStep::Action("grasp", {"bottle7"})}), ::testing::HasSubstr("unknown object 'bottle7'"));
  EXPECT_THAT(error({ExecutedStep::Action("grasp", {})}), ::testing::HasSubstr("expected 1 arguments, got 0"));
  EXPECT_THAT(error({ExecutedStep::Action("grasp", {"bottle0"}), ExecutedStep::Action("grasp", {"bottle1"})}),
              ::testing::HasSubstr("step 1 'grasp(bottle1)': its precondition is not known to hold"));
  EXPECT_THAT(error({ExecutedStep::Observation("isSpillable(bottle0)", "maybe")}),
              ::testing::HasSubstr("must be 'true' or 'false'"));
  EXPECT_THAT(error({ExecutedStep::Observation("isHeavy(bottle0)", "true")}),
              ::testing::HasSubstr("not a ground atom or function term"));
}

}  // namespace
}  // namespace kaboum::planner
