// The .kab reader: accepted notation and one test per kind of bad input.

#include <gmock/gmock.h>

#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

using ::testing::HasSubstr;

const char* const kDomain = R"(domain d
  types: object, robot
  predicates: p(object), q(object, robot), flag
  functions: f(object) : robot
  externs: near(object, robot) : bool, pick(object) : robot
  action a(?o : object, ?r : robot)
    preconds: K(p(?o)) & K(!q(?o, ?r)) & K(?r = f(?o))
    effects: add(Kf, q(?o, ?r))
end
)";

// Parses `text` as a domain and returns the ParseError (fails if it parses).
ParseError DomainError(const std::string& text) {
  try {
    ParseDomain(text, "bad.kab");
  } catch (const ParseError& e) {
    return e;
  }
  ADD_FAILURE() << "no ParseError for:\n" << text;
  return ParseError({"", 0, 0}, "");
}

std::string WithAction(const std::string& action) {
  std::string d = kDomain;
  return d.insert(d.rfind("end"), action + "\n");
}

TEST(PlannerLanguage, ParsesDomainAndProblem) {
  // A domain with every declaration kind and a problem parse into resolved indices.
  const auto domain = ParseDomain(kDomain, "d.kab");
  EXPECT_EQ(domain->types.size(), 2u);
  EXPECT_EQ(domain->predicates.size(), 3u);
  EXPECT_EQ(domain->externs[1].result_type, 1);
  ASSERT_EQ(domain->actions.size(), 1u);
  EXPECT_EQ(domain->actions[0].num_parameters, 2);
  const Problem p = ParseProblem(
      "problem pr for d\n objects: o1, o2 : object\n r1 : robot\n init: add(Kf, p(o1))\n goal: K(q(o1, r1))\nend\n",
      "p.kab", *domain);
  EXPECT_EQ(p.objects.size(), 3u);
  EXPECT_EQ(p.init.size(), 1u);
}

TEST(PlannerLanguage, AcceptsPaperNotation) {
  // The paper's notation (K_f, ¬, ∧, ≠) reads like the ASCII one.
  const auto domain = ParseDomain(WithAction(
      "action b(?o : object, ?r : robot)\n preconds: K(\xC2\xAC" "p(?o)) \xE2\x88\xA7 K(?r \xE2\x89\xA0 f(?o))\n"
      " effects: add(K_f, \xC2\xAC" "flag)"), "paper.kab");
  const ActionDecl& b = domain->actions[1];
  EXPECT_EQ(b.precondition.kind, Formula::Kind::kAnd);
  EXPECT_FALSE(b.precondition.children[0].positive);
  EXPECT_FALSE(b.precondition.children[1].positive);  // != is a negated equality
  EXPECT_FALSE(b.effects[0].positive);
}

TEST(PlannerLanguage, SyntaxErrorNamesFileLineColumnAndExpectation) {
  // A missing ')' is reported at its file:line:column with what was expected.
  const ParseError e = DomainError("domain d\n  types: object\n  predicates: p(object\nend\n");
  EXPECT_EQ(e.where().file, "bad.kab");
  EXPECT_EQ(e.where().line, 4u);
  EXPECT_EQ(e.where().column, 1u);
  EXPECT_THAT(e.what(), HasSubstr("bad.kab:4:1: error: expected ')'"));
}

TEST(PlannerLanguage, UnexpectedCharacter) {
  // A character no token starts with is named with its position.
  const ParseError e = DomainError("domain d\n  types: object $\nend\n");
  EXPECT_EQ(e.where().line, 2u);
  EXPECT_EQ(e.where().column, 17u);
  EXPECT_THAT(e.message(), HasSubstr("unexpected character '$'"));
}

TEST(PlannerLanguage, UndeclaredSymbol) {
  // Using a predicate nobody declared is an error naming it.
  const ParseError e = DomainError(WithAction("action b(?o : object)\n preconds: K(isRed(?o))"));
  EXPECT_THAT(e.message(), HasSubstr("undeclared symbol 'isRed'"));
}

TEST(PlannerLanguage, UndeclaredType) {
  // A parameter of an undeclared type is an error naming the type.
  const ParseError e = DomainError(WithAction("action b(?o : widget)"));
  EXPECT_THAT(e.message(), HasSubstr("undeclared type 'widget'"));
}

TEST(PlannerLanguage, ArityMismatch) {
  // A predicate applied to the wrong number of arguments says how many it takes.
  const ParseError e = DomainError(WithAction("action b(?o : object)\n preconds: K(p(?o, ?o))"));
  EXPECT_THAT(e.message(), HasSubstr("predicate 'p' takes 1 argument(s), got 2"));
}

TEST(PlannerLanguage, TypeMismatch) {
  // A robot where an object is expected names both types.
  const ParseError e = DomainError(WithAction("action b(?r : robot)\n preconds: K(p(?r))"));
  EXPECT_THAT(e.message(), HasSubstr("type mismatch: argument 1 of predicate 'p' has type 'robot', expected 'object'"));
}

TEST(PlannerLanguage, UnknownExternName) {
  // extern(...) of a procedure not declared under externs: is an error.
  const ParseError e = DomainError(WithAction("action b(?o : object)\n preconds: K(extern(teleport(?o)))"));
  EXPECT_THAT(e.message(), HasSubstr("unknown extern 'teleport'"));
}

TEST(PlannerLanguage, UnboundVariable) {
  // A variable that no parameter or quantifier binds is an error.
  const ParseError e = DomainError(WithAction("action b(?o : object)\n preconds: K(p(?x))"));
  EXPECT_THAT(e.message(), HasSubstr("unbound variable '?x'"));
}

TEST(PlannerLanguage, UnsupportedConstruct) {
  // Numeric literals and extern calls in Kf are not part of the language.
  EXPECT_THAT(DomainError(WithAction("action b(?o : object)\n preconds: K(f(?o) = 3)")).message(),
              HasSubstr("unsupported construct: numeric literal '3'"));
  EXPECT_THAT(DomainError(WithAction("action b(?o : object, ?r : robot)\n effects: add(Kf, extern(near(?o, ?r)))"))
                  .message(),
              HasSubstr("unsupported construct"));
}

TEST(PlannerLanguage, DuplicateDeclaration) {
  // Declaring a symbol twice is an error.
  EXPECT_THAT(DomainError("domain d\n types: object\n predicates: p, p\nend\n").message(),
              HasSubstr("'p' is already declared"));
}

TEST(PlannerLanguage, ProblemForAnotherDomain) {
  // A problem must name the domain it is parsed with.
  const auto domain = ParseDomain(kDomain, "d.kab");
  try {
    ParseProblem("problem x for other\n goal: true\nend\n", "p.kab", *domain);
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_THAT(e.message(), HasSubstr("problem is for domain 'other', expected 'd'"));
    EXPECT_EQ(e.where().line, 1u);
  }
}

TEST(PlannerLanguage, UnregisteredExternIsReportedByPlan) {
  // Planning with a domain whose extern has no C++ binding throws InvalidArgument naming it.
  const Task task = ParseTask(WithAction("action b(?o : object, ?r : robot)\n preconds: K(extern(near(?o, ?r)))\n"
                                         " effects: add(Kf, flag)"),
                              "d.kab", "problem x for d\n objects: o : object\n r : robot\n goal: K(flag)\nend\n",
                              "p.kab");
  const ExternRegistry externs;
  try {
    Plan(task, externs);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("extern 'near'"));
  }
}

TEST(PlannerLanguage, MissingFileIsIoError) {
  // LoadTask on a missing file throws IoError naming the path.
  EXPECT_THROW(LoadTask("/nonexistent/d.kab", "/nonexistent/p.kab"), IoError);
}

TEST(PlannerLanguage, PddlErrorsHavePositions) {
  // Contingent PDDL errors carry file:line:column too.
  try {
    ParseContingentPddl("(define (domain d)\n (:predicates (p))\n (:action a :effect (q)))", "d.pddl",
                        "(define (problem x) (:domain d) (:goal (p)))", "p.pddl");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_EQ(e.where().file, "d.pddl");
    EXPECT_EQ(e.where().line, 3u);
    EXPECT_THAT(e.message(), HasSubstr("undeclared predicate 'q'"));
  }
}

}  // namespace
}  // namespace kaboum::planner
