// Plan trees: JSON round trip, schema errors, DOT/text output, cursor stepping, checks.

#include <gmock/gmock.h>

#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

using ::testing::HasSubstr;

PlanTree ForceSensingPlan() {
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  PlanResult r = Plan(task, externs);
  EXPECT_EQ(r.status, PlanStatus::kSolved);
  return r.plan;
}

TEST(PlannerPlanTree, JsonRoundTrip) {
  // PlanTreeFromJson(PlanTreeToJson(p)) reproduces every node and edge.
  const PlanTree plan = ForceSensingPlan();
  const PlanTree back = PlanTreeFromJson(PlanTreeToJson(plan, 2));
  ASSERT_EQ(back.nodes.size(), plan.nodes.size());
  EXPECT_EQ(back.root, plan.root);
  for (std::size_t i = 0; i < plan.nodes.size(); ++i) {
    EXPECT_EQ(back.nodes[i].kind, plan.nodes[i].kind);
    EXPECT_EQ(back.nodes[i].action, plan.nodes[i].action);
    EXPECT_EQ(back.nodes[i].arguments, plan.nodes[i].arguments);
    EXPECT_EQ(back.nodes[i].observation, plan.nodes[i].observation);
    ASSERT_EQ(back.nodes[i].branches.size(), plan.nodes[i].branches.size());
    for (std::size_t k = 0; k < plan.nodes[i].branches.size(); ++k) {
      EXPECT_EQ(back.nodes[i].branches[k].outcome, plan.nodes[i].branches[k].outcome);
      EXPECT_EQ(back.nodes[i].branches[k].node, plan.nodes[i].branches[k].node);
    }
  }
  EXPECT_EQ(PlanTreeToJson(back), PlanTreeToJson(plan));
}

TEST(PlannerPlanTree, JsonErrors) {
  // Malformed JSON, a bad schema and a dangling index are reported, not accepted.
  EXPECT_THROW(PlanTreeFromJson("{", "p.json"), ParseError);
  EXPECT_THROW(PlanTreeFromJson("{\"nodes\": [{\"kind\": \"jump\"}]}"), ParseError);
  EXPECT_THROW(PlanTreeFromJson("{\"nodes\": [{\"kind\": \"action\", \"action\": \"a\"}]}"), ParseError);
  EXPECT_THROW(PlanTreeFromJson("{\"root\": 0, \"nodes\": [{\"kind\": \"action\", \"action\": \"a\", \"next\": 7}]}"),
               InvalidArgument);
  EXPECT_THROW(PlanTreeFromJson("{\"root\": 0, \"nodes\": [{\"kind\": \"action\", \"action\": \"a\", \"next\": 0}]}"),
               InvalidArgument);  // a cycle
}

TEST(PlannerPlanTree, CursorFollowsBranches) {
  // The cursor walks action nodes with Next() and branch nodes with Next(outcome).
  const PlanTree plan = ForceSensingPlan();
  PlanCursor cursor(plan);
  std::vector<std::string> steps;
  while (!cursor.done()) {
    if (cursor.current().kind == PlanNode::Kind::kAction) {
      steps.push_back(cursor.current().ActionText());
      cursor.Next();
    } else {
      EXPECT_THAT(cursor.outcomes(), ::testing::UnorderedElementsAre("true", "false"));
      EXPECT_THROW(cursor.Next(), InvalidArgument);
      EXPECT_THROW(cursor.Next("maybe"), InvalidArgument);
      cursor.Next("false");  // every container turns out empty
    }
  }
  ASSERT_EQ(steps.size(), 7u);
  EXPECT_THAT(steps[2], HasSubstr("transfer("));
  EXPECT_THROW(cursor.Next(), InvalidArgument);
  EXPECT_THROW(PlanCursor(PlanTree{}), InvalidArgument);
}

TEST(PlannerPlanTree, DotTextAndContingentFf) {
  // DOT has a labelled edge per outcome; the text forms list every action.
  const PlanTree plan = ForceSensingPlan();
  const std::string dot = PlanTreeToDot(plan);
  EXPECT_THAT(dot, HasSubstr("digraph plan"));
  EXPECT_THAT(dot, HasSubstr("[label=\"true\"]"));
  EXPECT_THAT(dot, HasSubstr("shape=diamond"));
  EXPECT_THAT(PlanTreeToText(plan), HasSubstr("? isSpillable("));
  const std::string ff = PlanTreeToContingentFf(plan);
  EXPECT_THAT(ff, HasSubstr("ff: found plan as follows\n"));
  EXPECT_THAT(ff, HasSubstr("  0||0 --- grasp "));
  EXPECT_THAT(ff, HasSubstr(" --- TRUESON: "));
}

PlanNode Action(std::string name, std::vector<std::string> args, std::size_t next) {
  PlanNode n;
  n.kind = PlanNode::Kind::kAction;
  n.action = std::move(name);
  n.arguments = std::move(args);
  n.next = next;
  return n;
}

PlanNode Branch(std::string observation, std::vector<PlanEdge> edges) {
  PlanNode n;
  n.kind = PlanNode::Kind::kBranch;
  n.observation = std::move(observation);
  n.branches = std::move(edges);
  return n;
}

TEST(PlannerPlanTree, ContingentFfLayers) {
  // Contingent-FF's form: steps "layer||index" between dividers, an action followed by a
  // true/false branch is one TRUESON/FALSESON step, "L||-1" ends a branch, a node both
  // outcomes share keeps one id, and a branch no action precedes (or a multi-valued one)
  // is an ":observe" step.
  PlanTree sensing;
  sensing.nodes = {Action("sense", {"a"}, 1),
                   Branch("p(a)", {{"true", 2}, {"false", 3}}),
                   Action("go", {"a"}, 4),
                   PlanNode{},
                   Branch("q", {{"false", 5}, {"true", 5}}),
                   Action("fin", {}, 6),
                   PlanNode{}};
  const std::string divider = "-------------------------------------------------\n";
  EXPECT_EQ(PlanTreeToContingentFf(sensing),
            "ff: found plan as follows\n" + divider +
                "  0||0 --- sense a --- TRUESON: 1||0 --- FALSESON: 1||-1\n" + divider +
                "  1||0 --- go a --- TRUESON: 2||0 --- FALSESON: 2||0\n" + divider +
                "  2||0 --- fin --- SON: 3||-1\n" + divider);
  PlanTree observing;
  observing.nodes = {Branch("on(b1, b2)", {{"true", 1}, {"false", 2}}), PlanNode{}, Action("y", {}, 3),
                     Branch("colour(b1)", {{"red", 1}, {"blue", 4}}), Action("z", {"b1"}, 1)};
  EXPECT_EQ(PlanTreeToContingentFf(observing),
            "ff: found plan as follows\n" + divider +
                "  0||0 --- :observe (on b1 b2) --- TRUESON: 1||-1 --- FALSESON: 1||0\n" + divider +
                "  1||0 --- y --- SON: 2||0\n" + divider +
                "  2||0 --- :observe (colour b1) --- SON[red]: 3||-1 --- SON[blue]: 3||0\n" + divider +
                "  3||0 --- z b1 --- SON: 4||-1\n" + divider);
  PlanTree empty;
  empty.nodes.push_back(PlanNode{});
  EXPECT_EQ(PlanTreeToContingentFf(empty), "ff: found plan as follows\n" + divider);
  PlanTree dangling;
  dangling.nodes = {Action("a", {}, 7)};
  EXPECT_THROW(PlanTreeToContingentFf(dangling), InvalidArgument);
}

TEST(PlannerPlanTree, ValidatorRejectsWrongPlans) {
  // A plan missing a branch, or applying an action whose precondition is not known,
  // fails validation with a message naming the problem.
  const Task task = testing::LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  PlanTree plan = ForceSensingPlan();
  for (auto& n : plan.nodes)
    if (n.kind == PlanNode::Kind::kBranch) {
      n.branches.pop_back();
      break;
    }
  ValidationResult v = ValidatePlan(task, plan, externs);
  EXPECT_FALSE(v.valid);
  EXPECT_THAT(v.error, HasSubstr("has no branch"));
  EXPECT_TRUE(v.exhaustive);
  PlanTree wrong;
  wrong.nodes.resize(2);
  wrong.nodes[0].kind = PlanNode::Kind::kAction;
  wrong.nodes[0].action = "transfer";
  wrong.nodes[0].arguments = {"bottle0"};
  wrong.nodes[0].next = 1;
  v = ValidatePlan(task, wrong, externs);
  EXPECT_FALSE(v.valid);
  EXPECT_THAT(v.error, HasSubstr("precondition of transfer(bottle0) not known"));
  wrong.nodes[0].arguments = {"nobody"};
  EXPECT_THROW(ValidatePlan(task, wrong, externs), InvalidArgument);
}

TEST(PlannerPlanTree, LimitsAndCancellation) {
  // Expansion limits and a stop token end the search with a status, not an exception.
  const Task task = testing::StackedTask(8);
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kBreadthFirst;
  options.max_expansions = 10;
  PlanResult r = Plan(task, externs, options);
  EXPECT_EQ(r.status, PlanStatus::kLimitReached);
  EXPECT_EQ(r.limit, "expansions");
  EXPECT_TRUE(r.plan.empty());
  std::stop_source stop;
  stop.request_stop();
  r = Plan(task, externs, {}, stop.get_token());
  EXPECT_EQ(r.status, PlanStatus::kCancelled);
  // Memory and time limits end every engine the same way (the root state alone is over one
  // byte; grounding alone takes longer than a nanosecond).
  for (SearchAlgorithm algorithm : {SearchAlgorithm::kBreadthFirst,
                                    SearchAlgorithm::kIterativeDeepening,
                                    SearchAlgorithm::kGreedyBestFirst}) {
    SearchOptions limited;
    limited.algorithm = algorithm;
    limited.max_memory_bytes = 1;
    r = Plan(task, externs, limited);
    EXPECT_EQ(r.status, PlanStatus::kLimitReached) << ToString(algorithm);
    EXPECT_EQ(r.limit, "memory") << ToString(algorithm);
    limited.max_memory_bytes = 0;
    limited.time_limit = 1e-9;
    r = Plan(task, externs, limited);
    EXPECT_EQ(r.status, PlanStatus::kLimitReached) << ToString(algorithm);
    EXPECT_EQ(r.limit, "time") << ToString(algorithm);
    EXPECT_TRUE(r.plan.empty());
  }
  options.max_expansions = 0;
  options.time_limit = -1;
  EXPECT_THROW(Plan(task, externs, options), InvalidArgument);
  EXPECT_THROW(ParseSearchAlgorithm("random"), InvalidArgument);
}

}  // namespace
}  // namespace kaboum::planner
