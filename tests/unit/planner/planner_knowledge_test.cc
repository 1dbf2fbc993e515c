// Knowledge-level inference and effects. Oracle: an action `go` whose precondition is the
// query under test and whose effect achieves the goal; the task is solvable in one step
// iff the query holds in the initial knowledge.

#include <gmock/gmock.h>

#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

const char* const kTypes = R"(
  types: object, colour
  predicates: p(object), q(object), done, r, s
  functions: c(object) : colour
  externs: heavy(object) : bool, paint(object) : colour
)";

// Does `query` hold in the knowledge given by `init`? (Plans with breadth-first search.)
bool Holds(const std::string& query, const std::string& init, const ExternRegistry& externs,
           const std::string& extra_actions = "") {
  const std::string domain = std::string("domain k") + kTypes +
                             "  constants: a, b : object\n  red, blue : colour\n" + extra_actions +
                             "  action go\n    preconds: " + query + "\n    effects: add(Kf, done)\nend\n";
  const std::string problem = "problem k1 for k\n  init: " + init + "\n  goal: K(done)\nend\n";
  const Task task = ParseTask(domain, "k.kab", problem, "k1.kab");
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kBreadthFirst;
  options.max_depth = 1;
  const PlanResult r = Plan(task, externs, options);
  return r.status == PlanStatus::kSolved && r.plan.depth() == 1;
}

bool Holds(const std::string& query, const std::string& init) {
  const ExternRegistry externs;
  return Holds(query, init, externs);
}

const std::string kBase = "add(Kf, p(a)), add(Kf, !q(a)), add(Kf, c(a) = red), add(Kw, q(b))";

TEST(PlannerKnowledge, KnowQueries) {
  // K(p) / K(!p) hold only for literals known true / known false (open world).
  EXPECT_TRUE(Holds("K(p(a))", kBase));
  EXPECT_FALSE(Holds("K(!p(a))", kBase));
  EXPECT_TRUE(Holds("K(!q(a))", kBase));
  EXPECT_FALSE(Holds("K(q(a))", kBase));
  EXPECT_FALSE(Holds("K(p(b))", kBase));   // unknown
  EXPECT_FALSE(Holds("K(!p(b))", kBase));  // unknown
}

TEST(PlannerKnowledge, NegatedQueries) {
  // !K(p) holds when p is not known true (unknown or known false).
  EXPECT_FALSE(Holds("!K(p(a))", kBase));
  EXPECT_TRUE(Holds("!K(p(b))", kBase));
  EXPECT_TRUE(Holds("!K(q(a))", kBase));
  EXPECT_TRUE(Holds("!Kw(p(b))", kBase));
  EXPECT_FALSE(Holds("!Kv(c(a))", kBase));
}

TEST(PlannerKnowledge, KnowWhetherQueries) {
  // Kw(p) holds if p is known true, known false, or in Kw.
  EXPECT_TRUE(Holds("Kw(p(a))", kBase));
  EXPECT_TRUE(Holds("Kw(q(a))", kBase));
  EXPECT_TRUE(Holds("Kw(q(b))", kBase));
  EXPECT_FALSE(Holds("Kw(p(b))", kBase));
}

TEST(PlannerKnowledge, KnowValueAndEquality) {
  // Kv(t) holds for known values (and Kv entries); K(t = v) / K(t != v) need the value.
  EXPECT_TRUE(Holds("Kv(c(a))", kBase));
  EXPECT_FALSE(Holds("Kv(c(b))", kBase));
  EXPECT_TRUE(Holds("Kv(c(b))", kBase + ", add(Kv, c(b))"));
  EXPECT_TRUE(Holds("K(c(a) = red)", kBase));
  EXPECT_FALSE(Holds("K(c(a) = blue)", kBase));
  EXPECT_TRUE(Holds("K(c(a) != blue)", kBase));
  EXPECT_FALSE(Holds("K(c(b) != blue)", kBase));  // value unknown: neither = nor != known
  EXPECT_FALSE(Holds("K(c(b) = blue)", kBase));
}

TEST(PlannerKnowledge, ConnectivesAndQuantifiers) {
  // &, |, forallK and existsK combine knowledge queries over the objects of a type.
  EXPECT_TRUE(Holds("K(p(a)) & K(!q(a))", kBase));
  EXPECT_FALSE(Holds("K(p(a)) & K(p(b))", kBase));
  EXPECT_TRUE(Holds("K(p(b)) | K(p(a))", kBase));
  EXPECT_FALSE(Holds("forallK(?x : object) K(p(?x))", kBase));
  EXPECT_TRUE(Holds("forallK(?x : object) K(p(?x))", kBase + ", add(Kf, p(b))"));
  EXPECT_TRUE(Holds("existsK(?x : object) K(p(?x))", kBase));
  EXPECT_FALSE(Holds("existsK(?x : object) K(q(?x))", kBase));
  EXPECT_TRUE(Holds("forallK(?x : object) (K(p(?x)) | !K(p(?x)))", kBase));
}

TEST(PlannerKnowledge, KxReasoning) {
  // Exactly one of a Kx set: one known true -> the rest known false; all but one known
  // false -> the last known true; otherwise nothing is known.
  const std::string group = "add(Kx, oneof(p(a), p(b), q(a)))";
  EXPECT_FALSE(Holds("K(p(a))", group));
  EXPECT_FALSE(Holds("K(!p(a))", group));
  EXPECT_TRUE(Holds("K(!p(b)) & K(!q(a))", group + ", add(Kf, p(a))"));
  EXPECT_TRUE(Holds("K(q(a))", group + ", add(Kf, !p(a)), add(Kf, !p(b))"));
  EXPECT_FALSE(Holds("K(q(a))", group + ", add(Kf, !p(a))"));
}

TEST(PlannerKnowledge, KxReasoningAfterSensing) {
  // Sensing members of a Kx set one by one: the branch where all but one are false
  // knows the last one (the plan validates in every world).
  const std::string domain = std::string("domain k") + kTypes +
                             "  action look(?x : object)\n    effects: add(Kw, p(?x))\n"
                             "  action fix(?x : object)\n    preconds: K(p(?x))\n    effects: add(Kf, done)\nend\n";
  const std::string problem =
      "problem k1 for k\n  objects: a, b, d : object\n  init: add(Kx, oneof(p(a), p(b), p(d)))\n  goal: K(done)\nend\n";
  const Task task = ParseTask(domain, "k.kab", problem, "k1.kab");
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kBreadthFirst;
  const PlanResult r = testing::PlanAndValidate(task, externs, options);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_branches(), 2u);  // two looks suffice for three candidates
  EXPECT_EQ(r.plan.num_leaves(), 3u);
}

TEST(PlannerKnowledge, ConditionalEffects) {
  // cond => effect fires only when its knowledge condition holds before the action.
  const std::string actions =
      "  action t\n    effects: K(p(a)) => add(Kf, r), K(p(b)) => add(Kf, s)\n";
  const ExternRegistry externs;
  const std::string domain = std::string("domain k") + kTypes + "  constants: a, b : object\n" + actions + "end\n";
  const auto plan_for = [&](const std::string& init, const std::string& goal) {
    const Task task = ParseTask(domain, "k.kab",
                                "problem k1 for k\n init: " + init + "\n goal: " + goal + "\nend\n",
                                "k1.kab");
    SearchOptions o;
    o.algorithm = SearchAlgorithm::kBreadthFirst;
    return testing::PlanAndValidate(task, externs, o).status;
  };
  EXPECT_EQ(plan_for("add(Kf, p(a))", "K(r)"), PlanStatus::kSolved);
  EXPECT_EQ(plan_for("add(Kf, p(a))", "K(s)"), PlanStatus::kUnsolvable);
  EXPECT_EQ(plan_for("add(Kf, p(a)), add(Kf, p(b))", "K(r) & K(s)"), PlanStatus::kSolved);
}

TEST(PlannerKnowledge, QuantifiedEffects) {
  // forallK(?x : type) cond => effect applies to every object satisfying cond.
  const std::string domain = std::string("domain k") + kTypes +
                             "  action mark\n    effects: forallK(?x : object) K(p(?x)) => add(Kf, q(?x))\nend\n";
  const ExternRegistry externs;
  const auto status = [&](const std::string& goal) {
    const Task task = ParseTask(domain, "k.kab",
                                "problem k1 for k\n objects: a, b, d : object\n init: add(Kf, p(a)), add(Kf, p(d))\n"
                                " goal: " + goal + "\nend\n",
                                "k1.kab");
    SearchOptions o;
    o.algorithm = SearchAlgorithm::kBreadthFirst;
    return testing::PlanAndValidate(task, externs, o).status;
  };
  EXPECT_EQ(status("K(q(a)) & K(q(d))"), PlanStatus::kSolved);
  EXPECT_EQ(status("K(q(b))"), PlanStatus::kUnsolvable);
}

TEST(PlannerKnowledge, ExternQueriesAndCaching) {
  // extern(...) is called on every evaluation; extern*(...) once per argument tuple.
  int plain = 0, cached = 0;
  ExternRegistry externs;
  externs.RegisterPredicate("heavy", [&](std::span<const std::string> a) {
    ++plain;
    return a[0] == "a";
  });
  EXPECT_TRUE(Holds("K(extern(heavy(a)))", "add(Kf, r)", externs));
  EXPECT_FALSE(Holds("K(extern(heavy(b)))", "add(Kf, r)", externs));
  EXPECT_TRUE(Holds("K(!extern(heavy(b)))", "add(Kf, r)", externs));
  ExternRegistry cached_externs;
  cached_externs.RegisterPredicate("heavy", [&](std::span<const std::string>) {
    ++cached;
    return true;
  });
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(Holds("K(extern*(heavy(a))) & K(extern*(heavy(b)))", "add(Kf, r)", cached_externs));
  EXPECT_EQ(cached, 2);  // one call per distinct argument tuple, across three plans
  EXPECT_EQ(cached_externs.stats("heavy").calls, 2u);
  EXPECT_GE(cached_externs.stats("heavy").cache_hits, 4u);
  EXPECT_EQ(plain, 3);  // plain extern: evaluated anew in each of the three plans
}

TEST(PlannerKnowledge, ExternCacheIsSharedAndPersisted) {
  // Two registries sharing a cache call the procedure once; the cache survives JSON.
  auto cache = std::make_shared<ExternCache>();
  int calls = 0;
  const auto proc = [&](std::span<const std::string>) {
    ++calls;
    return ExternValue::Symbol("red");
  };
  ExternRegistry one(cache), two(cache);
  one.Register("paint", proc);
  two.Register("paint", proc);
  const std::vector<std::string> args{"a"};
  EXPECT_EQ(one.Call("paint", args, true).symbol, "red");
  EXPECT_EQ(two.Call("paint", args, true).symbol, "red");
  EXPECT_EQ(calls, 1);
  ExternCache restored;
  restored.LoadJson(cache->ToJson());
  ExternValue v;
  ASSERT_TRUE(restored.Lookup("paint", args, &v));
  EXPECT_EQ(v, ExternValue::Symbol("red"));
  EXPECT_THROW(restored.LoadJson("[{\"proc\": 1}]"), ParseError);
  EXPECT_THROW(one.Call("nope", args, false), InvalidArgument);
}

TEST(PlannerKnowledge, CacheHitHookSeesEveryAnswerTheCacheGives) {
  // A cache-hit hook is called with the arguments and value of each call the cache answers
  // (another registry's answer included), never for a call the procedure itself answers.
  auto cache = std::make_shared<ExternCache>();
  ExternRegistry one(cache), two(cache);
  const auto proc = [](std::span<const std::string> a) { return ExternValue::Truth(a[0] == "x"); };
  one.Register("p", proc);
  two.Register("p", proc);
  std::vector<std::pair<std::string, bool>> hits;
  two.SetCacheHitHook("p", [&](std::span<const std::string> a, const ExternValue& v) {
    hits.emplace_back(a[0], v.truth);
  });
  const std::vector<std::string> x{"x"}, y{"y"};
  one.Call("p", x, true);
  two.Call("p", x, true);  // answered by the cache: one's answer
  two.Call("p", y, true);  // runs the procedure
  two.Call("p", y, true);
  two.Call("p", y, false);  // not cached: runs
  EXPECT_EQ(hits, (std::vector<std::pair<std::string, bool>>{{"x", true}, {"y", false}}));
  EXPECT_THROW(two.SetCacheHitHook("p", nullptr), InvalidArgument);
}

TEST(PlannerKnowledge, FunctionAssignedFromExtern) {
  // add(Kf, c(?x) = extern(paint(?x))) stores the extern's term as the function's value.
  const std::string domain = std::string("domain k") + kTypes +
                             "  action colour(?x : object)\n    effects: add(Kf, c(?x) = extern*(paint(?x)))\nend\n";
  const Task task = ParseTask(domain, "k.kab",
                              "problem k1 for k\n objects: a : object\n red, blue : colour\n goal: K(c(a) = blue)\nend\n",
                              "k1.kab");
  ExternRegistry externs;
  externs.RegisterFunction("paint", [](std::span<const std::string>) { return std::string("blue"); });
  const PlanResult r = testing::PlanAndValidate(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_actions(), 1u);
}

TEST(PlannerKnowledge, KvSensingBranchesPerValue) {
  // A Kv sensing action splits the plan into one branch per possible value.
  const std::string domain = std::string("domain k") + kTypes +
                             "  action look(?x : object)\n    effects: add(Kv, c(?x))\n"
                             "  action act(?x : object, ?v : colour)\n    preconds: K(c(?x) = ?v)\n    effects: add(Kf, done)\nend\n";
  const Task task = ParseTask(domain, "k.kab",
                              "problem k1 for k\n objects: a : object\n red, blue, green : colour\n goal: K(done)\nend\n",
                              "k1.kab");
  const ExternRegistry externs;
  const PlanResult r = testing::PlanAndValidate(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_leaves(), 3u);
  const PlanNode& branch = r.plan.nodes[r.plan.nodes[r.plan.root].next];
  ASSERT_EQ(branch.kind, PlanNode::Kind::kBranch);
  EXPECT_EQ(branch.observation, "c(a)");
}

TEST(PlannerKnowledge, ExternsAreEvaluatedAfterKnowledgeTests) {
  // An extern written first in a precondition is only called where the knowledge tests
  // after it hold: once (for a), not for every object.
  const std::string domain = std::string("domain k") + kTypes +
                             "  action go(?x : object)\n    preconds: K(extern(heavy(?x))) & K(p(?x))\n"
                             "    effects: add(Kf, done)\nend\n";
  const Task task = ParseTask(domain, "k.kab",
                              "problem k1 for k\n objects: a, b, d, e : object\n"
                              " init: add(Kf, p(a)), add(Kf, !p(b)), add(Kf, !p(d))\n goal: K(done)\nend\n",
                              "k1.kab");
  ExternRegistry externs;
  externs.RegisterPredicate("heavy", [](std::span<const std::string>) { return true; });
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kBreadthFirst;
  const PlanResult r = testing::PlanAndValidate(task, externs, options);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.statistics.externs.at("heavy").calls, 1u);
}

TEST(PlannerKnowledge, HeuristicSeesThroughCachedExterns) {
  // The goal K(extern*(inside(box, at(o)))) is reached by moving o to a place where the
  // extern holds: hill-climbing generates only the helpful move there, and the
  // heuristic asks the extern once per place.
  const std::string domain = R"(domain m
  types: object, place
  functions: at(object) : place
  externs: inside(place, place) : bool
  constants: box : place
  action move(?o : object, ?from : place, ?to : place)
    preconds: K(at(?o) = ?from)
    effects: add(Kf, at(?o) = ?to)
end
)";
  const Task task = ParseTask(domain, "m.kab",
                              "problem m1 for m\n objects: o : object\n p1, p2, p3, p4, p5, p6 : place\n"
                              " init: add(Kf, at(o) = p1)\n goal: K(extern*(inside(box, at(o))))\nend\n",
                              "m1.kab");
  ExternRegistry externs;
  externs.RegisterPredicate("inside", [](std::span<const std::string> a) { return a[1] == "p5"; });
  const PlanResult r = testing::PlanAndValidate(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_actions(), 1u);
  EXPECT_LE(r.statistics.expansions, 2u);
  EXPECT_EQ(r.statistics.generated, 1u);  // only the helpful move(o, p1, p5)
  EXPECT_EQ(r.statistics.externs.at("inside").calls, 7u);  // box, p1..p6
}

}  // namespace
}  // namespace kaboum::planner
