// `kaboum plan D P --format cff` as a Contingent-FF consumer reads it. The reader here shares
// no code with the planner: it parses the plan text (Contingent-FF's "L||i --- ACTION ARGS
// --- SON: L+1||j" / "TRUESON: ... --- FALSESON: ..." lines), rebuilds the tree, and runs it
// in concrete worlds with its own PDDL state semantics (a world is the set of true ground
// atoms; STRIPS + conditional effects, deletes before adds, conditions read before the
// action; an :observe atom's truth picks the son). The worlds are the instance's hidden
// states and the worlds of the initial belief (unknown / oneof / or constraints,
// enumerated). Every step's precondition must hold and every branch end the goal.

#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_util.h"
#include "kaboum/client/cli.h"
#include "kaboum/common/exit_code.h"
#include "kaboum/common/file.h"
#include "kaboum/testing/contingent_suite.h"

namespace kaboum::client {
namespace {

// ---- S-expressions (lower-cased; ';' comments) ----

struct Sx {
  bool list = false;
  std::string atom;
  std::vector<Sx> items;
  const std::string& head() const {
    static const std::string none;
    return list && !items.empty() && !items[0].list ? items[0].atom : none;
  }
};

std::vector<Sx> ReadSx(const std::string& text) {
  std::vector<std::string> tokens;
  std::string cur;
  const auto flush = [&] {
    if (!cur.empty()) tokens.push_back(cur);
    cur.clear();
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == ';') {
      flush();
      while (i < text.size() && text[i] != '\n') ++i;
    } else if (c == '(' || c == ')') {
      flush();
      tokens.emplace_back(1, c);
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      flush();
    } else {
      cur += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  flush();
  std::size_t pos = 0;
  const std::function<Sx()> read = [&]() -> Sx {
    Sx e;
    if (tokens.at(pos) == "(") {
      ++pos;
      e.list = true;
      while (tokens.at(pos) != ")") e.items.push_back(read());
      ++pos;
    } else {
      e.atom = tokens.at(pos++);
    }
    return e;
  };
  std::vector<Sx> out;
  while (pos < tokens.size()) out.push_back(read());
  return out;
}

// ---- the instance's semantics ----

using World = std::set<std::string>;  // true ground atoms, "pred arg ..."
using Binding = std::map<std::string, std::string>;

struct Schema {
  std::vector<std::string> params;
  const Sx* pre = nullptr;
  const Sx* effect = nullptr;
  std::vector<const Sx*> observe;
};

// A literal "atom" (positive) or "-atom"; a member of oneof / or is a conjunction of them.
using Conjunction = std::vector<std::string>;

struct Instance {
  std::vector<Sx> domain_text, problem_text, hidden_text;
  std::map<std::string, Schema> actions;
  std::map<std::string, std::string> type_parent;
  std::vector<std::pair<std::string, std::string>> objects;  // name, type
  World known;
  std::set<std::string> unknown;
  std::vector<std::pair<bool, std::vector<Conjunction>>> constraints;  // (exactly one?, members)
  const Sx* goal = nullptr;
  std::vector<World> hidden;  // true atoms of each hidden state (with `known`)
};

std::vector<std::pair<std::string, std::string>> TypedNames(const std::vector<Sx>& items,
                                                            std::size_t from) {
  std::vector<std::pair<std::string, std::string>> out;
  std::size_t pending = 0;
  for (std::size_t i = from; i < items.size(); ++i) {
    if (!items[i].list && items[i].atom == "-" && i + 1 < items.size()) {
      for (std::size_t k = out.size() - pending; k < out.size(); ++k)
        out[k].second = items[i + 1].atom;
      pending = 0;
      ++i;
      continue;
    }
    out.push_back({items[i].atom, "object"});
    ++pending;
  }
  return out;
}

bool IsA(const Instance& in, std::string type, const std::string& of) {
  for (int guard = 0; guard < 64; ++guard) {
    if (type == of || of == "object") return true;
    const auto it = in.type_parent.find(type);
    if (it == in.type_parent.end()) return false;
    type = it->second;
  }
  return false;
}

std::string Ground(const Sx& atom, const Binding& b) {
  std::string out;
  for (const Sx& x : atom.items) {
    const auto it = b.find(x.atom);
    out += (out.empty() ? "" : " ") + (it != b.end() ? it->second : x.atom);
  }
  return out;
}

// Literals of a (nested) conjunction, "-atom" for a negative one.
void Literals(const Sx& e, Conjunction* out) {
  if (e.head() == "and") {
    for (std::size_t i = 1; i < e.items.size(); ++i) Literals(e.items[i], out);
  } else if (e.head() == "not") {
    out->push_back("-" + Ground(e.items[1], {}));
  } else if (e.list && !e.items.empty()) {
    out->push_back(Ground(e, {}));
  }
}

void InitFact(Instance* in, const Sx& e) {
  const std::string& h = e.head();
  if (h == "and") {
    for (std::size_t i = 1; i < e.items.size(); ++i) InitFact(in, e.items[i]);
  } else if (h == "unknown") {
    Conjunction c;
    Literals(e.items[1], &c);
    for (const auto& l : c) in->unknown.insert(l[0] == '-' ? l.substr(1) : l);
  } else if (h == "oneof" || h == "or" || h == "invariant") {
    std::vector<Conjunction> members;
    for (std::size_t i = 1; i < e.items.size(); ++i) {
      members.emplace_back();
      Literals(e.items[i], &members.back());
      for (const auto& l : members.back()) in->unknown.insert(l[0] == '-' ? l.substr(1) : l);
    }
    in->constraints.push_back({h == "oneof", std::move(members)});
  } else if (h != "not") {
    in->known.insert(Ground(e, {}));
  }
}

void HiddenSections(Instance* in, const Sx& e) {
  if (!e.list) return;
  if (e.head() == ":hidden") {
    World w = in->known;
    for (std::size_t i = 1; i < e.items.size(); ++i) {
      Conjunction c;
      Literals(e.items[i], &c);
      for (const auto& l : c)
        if (l[0] != '-') w.insert(l);
    }
    in->hidden.push_back(std::move(w));
    return;
  }
  for (const Sx& c : e.items) HiddenSections(in, c);
}

void Load(const kaboum::testing::ContingentInstance& c, Instance* in) {
  in->domain_text = ReadSx(ReadFile(c.domain));
  in->problem_text = ReadSx(ReadFile(c.problem));
  if (!c.hidden.empty()) in->hidden_text = ReadSx(ReadFile(c.hidden));
  for (const Sx& sec : in->domain_text.at(0).items) {
    if (sec.head() == ":types") {
      for (const auto& [t, parent] : TypedNames(sec.items, 1))
        if (parent != "object") in->type_parent[t] = parent;
    } else if (sec.head() == ":constants") {
      for (const auto& o : TypedNames(sec.items, 1)) in->objects.push_back(o);
    } else if (sec.head() == ":action") {
      Schema& a = in->actions[sec.items.at(1).atom];
      for (std::size_t i = 2; i + 1 < sec.items.size(); i += 2) {
        const std::string& key = sec.items[i].atom;
        const Sx& value = sec.items[i + 1];
        if (key == ":parameters") {
          for (const auto& [v, t] : TypedNames(value.items, 0)) a.params.push_back(v);
        } else if (key == ":precondition") {
          a.pre = &value;
        } else if (key == ":effect") {
          a.effect = &value;
        } else if (key == ":observe") {
          if (value.head() == "and") {
            for (std::size_t k = 1; k < value.items.size(); ++k)
              a.observe.push_back(&value.items[k]);
          } else {
            a.observe.push_back(value.head() == "not" ? &value.items[1] : &value);
          }
        }
      }
    }
  }
  for (const Sx& sec : in->problem_text.at(0).items) {
    if (sec.head() == ":objects") {
      for (const auto& o : TypedNames(sec.items, 1)) in->objects.push_back(o);
    } else if (sec.head() == ":init") {
      for (std::size_t i = 1; i < sec.items.size(); ++i) InitFact(in, sec.items[i]);
    } else if (sec.head() == ":goal") {
      in->goal = &sec.items.at(1);
    }
  }
  for (const Sx& f : in->problem_text) HiddenSections(in, f);
  for (const Sx& f : in->hidden_text) HiddenSections(in, f);
}

bool Holds(const Instance& in, const Sx& f, const World& w, Binding b);

bool Quantified(const Instance& in, const Sx& f, const World& w, const Binding& b, bool all) {
  const auto vars = TypedNames(f.items.at(1).items, 0);
  const std::function<bool(std::size_t, Binding)> rec = [&](std::size_t k, Binding bb) {
    if (k == vars.size()) return Holds(in, f.items.at(2), w, bb);
    for (const auto& [o, t] : in.objects) {
      if (!IsA(in, t, vars[k].second)) continue;
      bb[vars[k].first] = o;
      if (rec(k + 1, bb) != all) return !all;
    }
    return all;
  };
  return rec(0, b);
}

bool Holds(const Instance& in, const Sx& f, const World& w, Binding b) {
  const std::string& h = f.head();
  if (!f.list || f.items.empty()) return true;
  if (h == "and") {
    for (std::size_t i = 1; i < f.items.size(); ++i)
      if (!Holds(in, f.items[i], w, b)) return false;
    return true;
  }
  if (h == "or") {
    for (std::size_t i = 1; i < f.items.size(); ++i)
      if (Holds(in, f.items[i], w, b)) return true;
    return false;
  }
  if (h == "not") return !Holds(in, f.items.at(1), w, b);
  if (h == "imply") return !Holds(in, f.items.at(1), w, b) || Holds(in, f.items.at(2), w, b);
  if (h == "forall" || h == "exists") return Quantified(in, f, w, b, h == "forall");
  if (h == "=") {
    const auto value = [&](const Sx& x) { return b.count(x.atom) ? b.at(x.atom) : x.atom; };
    return value(f.items.at(1)) == value(f.items.at(2));
  }
  return w.count(Ground(f, b)) > 0;
}

// Collects the effect's deletes and adds; conditions are read in `before`.
void Effects(const Instance& in, const Sx& e, const World& before, const Binding& b, World* add,
             World* del) {
  const std::string& h = e.head();
  if (!e.list || e.items.empty()) return;
  if (h == "and") {
    for (std::size_t i = 1; i < e.items.size(); ++i) Effects(in, e.items[i], before, b, add, del);
  } else if (h == "not") {
    del->insert(Ground(e.items.at(1), b));
  } else if (h == "when") {
    if (Holds(in, e.items.at(1), before, b)) Effects(in, e.items.at(2), before, b, add, del);
  } else if (h == "forall") {
    const auto vars = TypedNames(e.items.at(1).items, 0);
    const std::function<void(std::size_t, Binding)> rec = [&](std::size_t k, Binding bb) {
      if (k == vars.size()) return Effects(in, e.items.at(2), before, bb, add, del);
      for (const auto& [o, t] : in.objects)
        if (IsA(in, t, vars[k].second)) {
          bb[vars[k].first] = o;
          rec(k + 1, bb);
        }
    };
    rec(0, b);
  } else {
    ASSERT_NE(h, "oneof") << "non-deterministic effect";
    add->insert(Ground(e, b));
  }
}

// 1 true, 0 false, -1 not decided yet (an atom of `free` without a value).
int Member(const Conjunction& c, const World& w, const std::map<std::string, int>& value) {
  int result = 1;
  for (const auto& l : c) {
    const bool neg = l[0] == '-';
    const std::string atom = neg ? l.substr(1) : l;
    const auto it = value.find(atom);
    const int v = it != value.end() ? it->second : static_cast<int>(w.count(atom));
    if (v < 0) {
      result = -1;
    } else if ((v == 1) == neg) {
      return 0;
    }
  }
  return result;
}

bool Consistent(const Instance& in, const World& w, const std::map<std::string, int>& value) {
  for (const auto& [exactly_one, members] : in.constraints) {
    int n_true = 0, n_open = 0;
    for (const auto& m : members) {
      const int v = Member(m, w, value);
      n_true += v == 1;
      n_open += v < 0;
    }
    if (exactly_one ? (n_true > 1 || n_true + n_open == 0) : n_true + n_open == 0) return false;
  }
  return true;
}

// The worlds of the initial belief: every assignment of the unknown atoms the constraints
// allow (false when more than `limit`).
bool BeliefWorlds(const Instance& in, std::size_t limit, std::vector<World>* out) {
  std::vector<std::string> atoms;
  for (const auto& a : in.unknown)
    if (!in.known.count(a)) atoms.push_back(a);
  std::map<std::string, int> value;
  for (const auto& a : atoms) value[a] = -1;
  const std::function<bool(std::size_t)> rec = [&](std::size_t k) {
    if (!Consistent(in, in.known, value)) return true;
    if (k == atoms.size()) {
      World w = in.known;
      for (const auto& [a, v] : value)
        if (v == 1) w.insert(a);
      out->push_back(std::move(w));
      return out->size() <= limit;
    }
    for (int v : {0, 1}) {
      value[atoms[k]] = v;
      if (!rec(k + 1)) return false;
    }
    value[atoms[k]] = -1;
    return true;
  };
  return rec(0);
}

// ---- the Contingent-FF plan text ----

struct Step {
  std::string op;
  std::vector<std::string> args;            // for ":observe": the atom's words without parentheses
  std::vector<std::pair<long, long>> sons;  // one (SON) or two (TRUESON, FALSESON)
};

std::pair<long, long> Id(const std::string& text) {
  const auto bars = text.find("||");
  if (bars == std::string::npos) throw std::runtime_error("bad step id '" + text + "'");
  return {std::stol(text.substr(0, bars)), std::stol(text.substr(bars + 2))};
}

// Parses the plan: "ff: found plan as follows", then step lines and 49-dash dividers up to
// the first empty line. Checks the layer of each line and of each son.
std::map<std::pair<long, long>, Step> ParseCff(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line) && line.find("ff: found plan as follows") == std::string::npos) {
  }
  if (!in) throw std::runtime_error("no 'ff: found plan as follows'");
  std::map<std::pair<long, long>, Step> steps;
  long layer = -1;
  while (std::getline(in, line) && !line.empty()) {
    if (line == std::string(49, '-')) {
      ++layer;
      continue;
    }
    std::vector<std::string> parts;  // split on " --- "
    for (std::size_t from = 0;;) {
      const auto at = line.find(" --- ", from);
      parts.push_back(line.substr(from, at == std::string::npos ? std::string::npos : at - from));
      if (at == std::string::npos) break;
      from = at + 5;
    }
    if (parts.size() != 3 && parts.size() != 4)
      throw std::runtime_error("bad step line '" + line + "'");
    std::istringstream head(parts[0]);
    std::string id_text;
    head >> id_text;
    const auto id = Id(id_text);
    if (id.first != layer)
      throw std::runtime_error("step " + id_text + " listed in layer " + std::to_string(layer));
    Step s;
    std::istringstream words(parts[1]);
    std::string w;
    words >> s.op;
    while (words >> w) {
      std::string clean;
      for (char c : w)
        if (c != '(' && c != ')')
          clean += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (!clean.empty()) s.args.push_back(clean);
    }
    for (auto& c : s.op) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const std::vector<std::string> labels =
        parts.size() == 3 ? std::vector<std::string>{"SON: "}
                          : std::vector<std::string>{"TRUESON: ", "FALSESON: "};
    for (std::size_t k = 0; k < labels.size(); ++k) {
      const std::string& p = parts[2 + k];
      if (p.rfind(labels[k], 0) != 0)
        throw std::runtime_error("expected '" + labels[k] + "' in '" + line + "'");
      s.sons.push_back(Id(p.substr(labels[k].size())));
      if (s.sons.back().first != layer + 1)
        throw std::runtime_error("son of " + id_text + " not in the next layer");
    }
    if (!steps.emplace(id, std::move(s)).second)
      throw std::runtime_error("step " + id_text + " listed twice");
  }
  for (const auto& [id, s] : steps)
    for (const auto& son : s.sons)
      if (son.second >= 0 && !steps.count(son))
        throw std::runtime_error("son " + std::to_string(son.first) + "||" +
                                 std::to_string(son.second) + " missing");
  return steps;
}

// Runs the plan in `w`; returns "" or what went wrong. `depth` gets the actions taken.
std::string RunPlan(const Instance& in, const std::map<std::pair<long, long>, Step>& steps, World w,
                    long* depth) {
  std::pair<long, long> at{0, steps.count({0, 0}) ? 0 : -1};
  *depth = 0;
  for (long taken = 0; at.second >= 0; ++taken) {
    if (taken > 100000) return "a branch longer than 100000 steps";
    const Step& s = steps.at(at);
    const std::string where = std::to_string(at.first) + "||" + std::to_string(at.second);
    std::string observed;
    if (s.op == ":observe") {
      for (const auto& a : s.args) observed += (observed.empty() ? "" : " ") + a;
    } else {
      const auto it = in.actions.find(s.op);
      if (it == in.actions.end()) return where + ": no action '" + s.op + "'";
      const Schema& a = it->second;
      ++*depth;
      if (a.params.size() != s.args.size()) return where + ": wrong number of arguments";
      Binding b;
      for (std::size_t k = 0; k < a.params.size(); ++k) b[a.params[k]] = s.args[k];
      if (a.pre && !Holds(in, *a.pre, w, b)) return where + ": precondition of " + s.op + " false";
      if (a.effect) {
        World add, del;
        Effects(in, *a.effect, w, b, &add, &del);
        for (const auto& x : del) w.erase(x);
        w.insert(add.begin(), add.end());
      }
      if (s.sons.size() == 2) {
        if (a.observe.size() != 1)
          return where + ": a sensing step of an action that observes no one atom";
        observed = Ground(*a.observe[0], b);
      }
    }
    at = s.sons.size() == 2 ? s.sons[w.count(observed) ? 0 : 1] : s.sons.at(0);
  }
  if (!Holds(in, *in.goal, w, {})) return "goal false at the end of a branch";
  return "";
}

using testing::RunKaboum;

class CffReader : public ::testing::TestWithParam<kaboum::testing::ContingentInstance> {};

TEST_P(CffReader, AcceptsThePlan) {
  // The Contingent-FF text of the instance's plan reads back as a tree whose every branch,
  // run in every hidden state and initial-belief world, applies each action and ends in the
  // goal; its longest branch is the depth the statistics report.
  const auto& c = GetParam();
  std::vector<std::string> args{"plan", c.domain.string(), c.problem.string(), "--format", "cff"};
  if (!c.hidden.empty()) args.insert(args.end(), {"--hidden", c.hidden.string()});
  const std::uint64_t bound = kaboum::testing::ContingentSearchBound(c.name);
  if (bound) args.insert(args.end(), {"--max-expansions", std::to_string(bound)});
  std::string out;
  const int code = RunKaboum(args, &out);
  if (bound && (code == ToInt(ExitCode::kLimitReached) || code == ToInt(ExitCode::kUnsolvable))) {
    EXPECT_NE(out.find("ff: no plan found"), std::string::npos) << out;
    return;  // no plan within the bounded search (the planner's suite test says why)
  }
  ASSERT_EQ(code, 0) << out;
  std::map<std::pair<long, long>, Step> steps;
  ASSERT_NO_THROW(steps = ParseCff(out)) << out;
  Instance in;
  Load(c, &in);
  ASSERT_NE(in.goal, nullptr);
  std::vector<World> worlds = in.hidden;
  for (const World& h : worlds)
    EXPECT_TRUE(Consistent(in, h, {})) << c.name << ": a hidden state breaks :init";
  std::vector<World> belief;
  const bool enumerated = BeliefWorlds(in, 4096, &belief);
  if (enumerated || worlds.empty()) worlds.insert(worlds.end(), belief.begin(), belief.end());
  ASSERT_FALSE(worlds.empty());
  long deepest = 0;
  for (std::size_t i = 0; i < worlds.size(); ++i) {
    long depth = 0;
    const std::string error = RunPlan(in, steps, worlds[i], &depth);
    ASSERT_EQ(error, "") << c.name << ", world " << i << "\n" << out;
    deepest = std::max(deepest, depth);
  }
  // The most action steps on one branch (":observe" steps are no actions); the worlds
  // follow some of the branches.
  std::map<std::pair<long, long>, long> memo;
  const std::function<long(std::pair<long, long>)> actions_below =
      [&](std::pair<long, long> id) -> long {
    if (id.second < 0) return 0;
    if (const auto it = memo.find(id); it != memo.end()) return it->second;
    const Step& s = steps.at(id);
    long most = 0;
    for (const auto& son : s.sons) most = std::max(most, actions_below(son));
    return memo[id] = most + (s.op == ":observe" ? 0 : 1);
  };
  const long layers = actions_below({0, steps.count({0, 0}) ? 0 : -1});
  EXPECT_LE(deepest, layers);
  const auto stats = out.find("\n\nstatus: solved\nplan: ");
  ASSERT_NE(stats, std::string::npos) << out;
  EXPECT_NE(out.find(", depth " + std::to_string(layers) + "\n", stats), std::string::npos) << out;
  for (const char* field : {"\nexpansions: ", "\ngenerated states: ", "\ntime: "})
    EXPECT_NE(out.find(field, stats), std::string::npos) << field;
}

INSTANTIATE_TEST_SUITE_P(
    Instances, CffReader, ::testing::ValuesIn(kaboum::testing::ContingentInstances()),
    [](const ::testing::TestParamInfo<kaboum::testing::ContingentInstance>& param) {
      return kaboum::testing::TestNameOf(param.param.name);
    });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(CffReader);

TEST(CffReaderData, Present) {
  // The reader's suite has one test per contingent instance; this one says so without data.
  KABOUM_REQUIRE_SHARED_DATA("contingent");
  EXPECT_FALSE(kaboum::testing::ContingentInstances().empty());
}

}  // namespace
}  // namespace kaboum::client
