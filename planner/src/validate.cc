// Plan validation by simulation in concrete worlds. It shares the knowledge-state
// semantics (queries, effects) with the planner but none of the search code, and checks
// the knowledge it tracks against a concrete world at every step.

#include "kaboum/planner/validate.h"

#include <functional>
#include <random>
#include <unordered_map>

#include "model_internal.h"

namespace kaboum::planner {

namespace {

using internal::Evaluator;
using internal::GEffect;
using internal::GFormula;
using internal::GroundAction;
using internal::KState;
using internal::kUnknown;
using internal::Model;

struct World {
  std::vector<char> atoms;  // truth of every atom
  std::vector<int> values;  // value of every fterm (kUnknown if irrelevant)
};

class Validator {
 public:
  Validator(const Task& task, const PlanTree& plan, const ExternRegistry& externs,
            const ValidateOptions& options)
      : model_(task), eval_(model_, externs), plan_(plan), options_(options) {
    plan.Validate();
    if (!options.trace_terms.empty()) trace_.resize(plan.nodes.size());
    for (int a = 0; a < model_.num_atoms(); ++a) atom_by_name_[model_.AtomName(a)] = a;
    for (int f = 0; f < model_.num_fterms(); ++f) fterm_by_name_[model_.FTermName(f)] = f;
    for (const auto& name : options_.trace_terms) {
      auto it = fterm_by_name_.find(name);
      // A 0-ary function may be named with or without its parentheses.
      if (it == fterm_by_name_.end() && name.size() > 2 && name.compare(name.size() - 2, 2, "()") == 0)
        it = fterm_by_name_.find(name.substr(0, name.size() - 2));
      if (it == fterm_by_name_.end())
        throw InvalidArgument("ValidatePlan: trace term '" + name + "' is not a ground function term of the task");
      traced_.push_back(it->second);
    }
    actions_.resize(plan.nodes.size());
    for (std::size_t i = 0; i < plan.nodes.size(); ++i) {
      const PlanNode& n = plan.nodes[i];
      if (n.kind == PlanNode::Kind::kAction) GroundNode(i, n);
      if (n.kind == PlanNode::Kind::kBranch && !atom_by_name_.count(n.observation) &&
          !fterm_by_name_.count(n.observation))
        throw InvalidArgument("plan node " + std::to_string(i) + " observes '" + n.observation +
                              "', which is not a ground atom or function term of the task");
    }
  }

  ValidationResult Run() {
    ValidationResult result;
    if (plan_.empty()) {
      result.error = "the plan is empty";
      return result;
    }
    std::vector<World> worlds;
    result.exhaustive = MakeWorlds(&worlds);
    for (std::size_t w = 0; w < worlds.size(); ++w) {
      ++result.worlds_checked;
      std::string error = Simulate(worlds[w]);
      if (!error.empty()) {
        result.error = "world " + std::to_string(w) + " (" + Describe(worlds[w]) + "): " + error;
        return result;
      }
    }
    result.valid = true;
    return result;
  }

  std::vector<NodeTrace> TakeTrace() { return std::move(trace_); }

 private:
  void GroundNode(std::size_t i, const PlanNode& n) {
    const Domain& d = model_.domain();
    const int schema = d.FindAction(n.action);
    if (schema < 0)
      throw InvalidArgument("plan node " + std::to_string(i) + ": unknown action '" + n.action + "'");
    const ActionDecl& decl = d.actions[static_cast<std::size_t>(schema)];
    if (static_cast<int>(n.arguments.size()) != decl.num_parameters)
      throw InvalidArgument("plan node " + std::to_string(i) + ": action '" + n.action + "' takes " +
                            std::to_string(decl.num_parameters) + " arguments, got " +
                            std::to_string(n.arguments.size()));
    std::vector<int> binding(decl.variables.size(), -1);
    for (std::size_t k = 0; k < n.arguments.size(); ++k) {
      const int o = model_.task().FindObject(n.arguments[k]);
      if (o < 0)
        throw InvalidArgument("plan node " + std::to_string(i) + ": unknown object '" +
                              n.arguments[k] + "'");
      if (!d.IsSubtype(model_.task().object(static_cast<std::size_t>(o)).type, decl.variables[k].type))
        throw InvalidArgument("plan node " + std::to_string(i) + ": argument '" + n.arguments[k] +
                              "' of '" + n.action + "' has the wrong type");
      binding[k] = o;
    }
    GroundAction g;
    g.schema = schema;
    g.args.assign(binding.begin(), binding.begin() + decl.num_parameters);
    g.pre = model_.GroundFormula(decl.precondition, binding);
    for (const auto& e : decl.effects) model_.GroundEffect(e, binding, &g.effects);
    actions_[i] = std::move(g);
  }

  // Builds the worlds; returns whether they cover every consistent world.
  bool MakeWorlds(std::vector<World>* worlds) {
    const KState& init = model_.initial_state();
    World base;
    base.atoms.assign(static_cast<std::size_t>(model_.num_atoms()), 0);
    base.values = init.values;
    for (int a = 0; a < model_.num_atoms(); ++a) base.atoms[static_cast<std::size_t>(a)] = eval_.KnownTrue(init, a);
    const auto& hidden = model_.task().problem.hidden_worlds;
    if (!hidden.empty()) {
      for (const auto& h : hidden) {
        World w = base;
        for (const auto& name : h) {
          auto it = atom_by_name_.find(name);
          if (it == atom_by_name_.end())
            throw InvalidArgument("hidden world names '" + name + "', not a ground atom of the task");
          w.atoms[static_cast<std::size_t>(it->second)] = 1;
        }
        worlds->push_back(std::move(w));
      }
      return true;
    }
    // Free atoms: unknown atoms the plan may sense or that take part in Kx groups and
    // clauses, plus unknown sensed function terms. Worlds are the assignments that
    // satisfy every group (exactly one) and clause, found by backtracking.
    std::vector<int> candidates = model_.sensed_atoms();
    for (const auto& g : init.kx) candidates.insert(candidates.end(), g.begin(), g.end());
    for (const auto& c : init.clauses)
      for (int lit : c) candidates.push_back(lit / 2);
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    std::vector<int> free_atoms;
    for (int a : candidates)
      if (!eval_.KnownTrue(init, a) && !eval_.KnownFalse(init, a)) free_atoms.push_back(a);
    std::vector<int> free_fterms;
    for (int f : model_.sensed_fterms())
      if (init.values[static_cast<std::size_t>(f)] == kUnknown) free_fterms.push_back(f);
    std::vector<int> value_of(static_cast<std::size_t>(model_.num_atoms()), -1);  // -1 free
    for (int a = 0; a < model_.num_atoms(); ++a)
      if (eval_.KnownTrue(init, a)) value_of[static_cast<std::size_t>(a)] = 1;
      else if (eval_.KnownFalse(init, a)) value_of[static_cast<std::size_t>(a)] = 0;
      else value_of[static_cast<std::size_t>(a)] = 0;  // irrelevant unknowns: false
    for (int a : free_atoms) value_of[static_cast<std::size_t>(a)] = -1;
    const auto consistent = [&]() {
      for (const auto& g : init.kx) {
        int n_true = 0, n_free = 0;
        for (int a : g) {
          n_true += value_of[static_cast<std::size_t>(a)] == 1;
          n_free += value_of[static_cast<std::size_t>(a)] == -1;
        }
        if (n_true > 1 || (n_true == 0 && n_free == 0)) return false;
      }
      for (const auto& c : init.clauses) {
        bool possible = false;
        for (int lit : c) {
          const int v = value_of[static_cast<std::size_t>(lit / 2)];
          possible = possible || v == -1 || v == ((lit & 1) == 0 ? 1 : 0);
        }
        if (!possible) return false;
      }
      return true;
    };
    std::vector<std::vector<int>> assignments;
    const std::uint64_t limit = options_.max_enumerated_worlds;
    std::mt19937_64 rng(options_.seed);
    bool randomised = false;
    std::function<bool(std::size_t)> search = [&](std::size_t k) -> bool {
      if (!consistent()) return false;
      if (k == free_atoms.size()) {
        assignments.push_back(value_of);
        return randomised || assignments.size() > limit;  // stop when done / over the limit
      }
      int first = 0;
      if (randomised) first = static_cast<int>(rng() & 1);
      for (int t = 0; t < 2; ++t) {
        value_of[static_cast<std::size_t>(free_atoms[k])] = first ^ t;
        if (search(k + 1)) {
          value_of[static_cast<std::size_t>(free_atoms[k])] = -1;
          return true;
        }
      }
      value_of[static_cast<std::size_t>(free_atoms[k])] = -1;
      return false;
    };
    search(0);
    bool exhaustive = assignments.size() <= limit;
    if (!exhaustive) {
      assignments.clear();
      randomised = true;
      for (std::uint64_t i = 0; i < options_.samples; ++i) search(0);
    }
    // Function terms: every value when few enough, else seeded samples.
    long double combos = 1;
    for (int f : free_fterms) combos *= static_cast<long double>(std::max<std::size_t>(1, model_.objects_of_type(model_.fterm_value_type(f)).size()));
    const bool all_values = combos * static_cast<long double>(assignments.size()) <= static_cast<long double>(limit);
    exhaustive = exhaustive && all_values;
    for (const auto& assignment : assignments) {
      World w = base;
      for (int a = 0; a < model_.num_atoms(); ++a) w.atoms[static_cast<std::size_t>(a)] = assignment[static_cast<std::size_t>(a)] == 1;
      std::vector<std::size_t> digits(free_fterms.size(), 0);
      while (true) {
        World wf = w;
        for (std::size_t k = 0; k < free_fterms.size(); ++k) {
          const auto& vals = model_.objects_of_type(model_.fterm_value_type(free_fterms[k]));
          std::size_t d = digits[k];
          if (!all_values && !vals.empty()) d = std::uniform_int_distribution<std::size_t>(0, vals.size() - 1)(rng);
          wf.values[static_cast<std::size_t>(free_fterms[k])] = vals.empty() ? kUnknown : vals[d];
        }
        worlds->push_back(std::move(wf));
        if (!all_values) break;
        std::size_t k = 0;
        while (k < digits.size() &&
               ++digits[k] >= std::max<std::size_t>(1, model_.objects_of_type(model_.fterm_value_type(free_fterms[k])).size()))
          digits[k++] = 0;
        if (k == digits.size()) break;
      }
    }
    return exhaustive;
  }

  std::string Describe(const World& w) const {
    std::string out;
    int shown = 0;
    for (int a : model_.sensed_atoms()) {
      if (shown++ == 8) return out + ", ...";
      out += (out.empty() ? "" : ", ") + std::string(w.atoms[static_cast<std::size_t>(a)] ? "" : "!") + model_.AtomName(a);
    }
    for (const auto& g : model_.initial_state().kx)
      for (int a : g)
        if (w.atoms[static_cast<std::size_t>(a)]) out += (out.empty() ? "" : ", ") + model_.AtomName(a);
    return out.empty() ? "no unknowns" : out;
  }

  // Truth of a knowledge formula read as a statement about the world.
  bool InWorld(const GFormula& f, const World& w, const KState& k) {
    switch (f.kind) {
      case GFormula::Kind::kTrue:
        return true;
      case GFormula::Kind::kFalse:
        return false;
      case GFormula::Kind::kLit:
        return (w.atoms[static_cast<std::size_t>(f.index)] != 0) == f.positive;
      case GFormula::Kind::kNot:
        return !InWorld(f.children[0], w, k);
      case GFormula::Kind::kAnd:
        for (const auto& c : f.children)
          if (!InWorld(c, w, k)) return false;
        return true;
      case GFormula::Kind::kOr:
        for (const auto& c : f.children)
          if (InWorld(c, w, k)) return true;
        return false;
      case GFormula::Kind::kEq: {
        KState world_state = k;  // evaluate terms with the world's function values
        for (std::size_t i = 0; i < w.values.size(); ++i)
          if (w.values[i] != kUnknown) world_state.values[i] = w.values[i];
        return eval_.Holds(f, world_state);
      }
      default:
        return eval_.Holds(f, k);  // Kw, Kv, dynamic atoms and externs: as known
    }
  }

  void ApplyToWorld(const std::vector<GEffect>& effects, const World& before, const KState& k, World* w) {
    for (const auto& e : effects) {
      switch (e.kind) {
        case GEffect::Kind::kKf:
          if (e.add) w->atoms[static_cast<std::size_t>(e.index)] = e.positive;
          break;
        case GEffect::Kind::kAssign: {
          if (e.args[0].kind != internal::GTerm::Kind::kFTerm) break;
          const int v = eval_.Value(e.args[1], k);
          if (v != kUnknown) w->values[static_cast<std::size_t>(e.args[0].index)] = v;
          break;
        }
        case GEffect::Kind::kWhen:  // a knowledge condition: fires as the planner knows
          if (eval_.Holds(e.condition, k)) ApplyToWorld(e.children, before, k, w);
          break;
        case GEffect::Kind::kWhenWorld:  // a world condition (contingent PDDL)
          if (InWorld(e.condition, before, k)) ApplyToWorld(e.children, before, k, w);
          break;
        default:
          break;  // del(Kf), Kw, Kv, Kx change knowledge, not the world
      }
    }
  }

  std::string CheckSound(const KState& k, const World& w, std::size_t node) const {
    for (int a = 0; a < model_.num_atoms(); ++a) {
      const bool truth = w.atoms[static_cast<std::size_t>(a)] != 0;
      if ((eval_.KnownTrue(k, a) && !truth) || (eval_.KnownFalse(k, a) && truth))
        return "after node " + std::to_string(node) + " the plan's knowledge says " +
               (truth ? "!" : "") + model_.AtomName(a) + " but the world disagrees";
    }
    for (std::size_t f = 0; f < k.values.size(); ++f)
      if (k.values[f] != kUnknown && w.values[f] != kUnknown && k.values[f] != w.values[f])
        return "after node " + std::to_string(node) + " the plan's knowledge says " +
               model_.FTermName(static_cast<int>(f)) + " = " + eval_.ValueName(k.values[f]) +
               " but the world has " + eval_.ValueName(w.values[f]);
    return {};
  }

  std::string Simulate(World world) {
    KState k = model_.initial_state();
    std::size_t i = plan_.root;
    for (std::uint64_t steps = 0;; ++steps) {
      if (steps > options_.max_steps) return "more than max_steps steps on one branch";
      const PlanNode& n = plan_.nodes[i];
      if (n.kind == PlanNode::Kind::kGoal) {
        if (!eval_.Holds(model_.goal(), k)) return "goal not known at goal node " + std::to_string(i);
        if (!InWorld(model_.goal(), world, k)) return "goal false in the world at goal node " + std::to_string(i);
        return {};
      }
      if (n.kind == PlanNode::Kind::kAction) {
        const GroundAction& a = actions_[i];
        if (!eval_.Holds(a.pre, k))
          return "precondition of " + n.ActionText() + " not known at node " + std::to_string(i);
        const World before = world;
        ApplyToWorld(a.effects, before, k, &world);
        const bool trace = !traced_.empty() && !trace_[i].visited;
        if (trace) trace_[i].before = TracedValues(k);
        k = eval_.Apply(a, k);
        if (trace) {
          trace_[i].after = TracedValues(k);
          trace_[i].visited = true;
        }
        if (std::string e = CheckSound(k, world, i); !e.empty()) return e;
        i = n.next;
        continue;
      }
      // Branch: the world decides the outcome.
      std::string outcome;
      if (auto it = atom_by_name_.find(n.observation); it != atom_by_name_.end()) {
        const int a = it->second;
        if (!eval_.InKw(k, a) && !eval_.KnownTrue(k, a) && !eval_.KnownFalse(k, a))
          return "node " + std::to_string(i) + " branches on " + n.observation + ", which was not sensed";
        const bool truth = world.atoms[static_cast<std::size_t>(a)] != 0;
        outcome = truth ? "true" : "false";
        eval_.SetKnown(&k, a, truth);
        eval_.Normalise(&k);
      } else {
        const int f = fterm_by_name_.at(n.observation);
        if (!eval_.InKv(k, f) && k.values[static_cast<std::size_t>(f)] == kUnknown)
          return "node " + std::to_string(i) + " branches on " + n.observation + ", whose value was not sensed";
        const int v = world.values[static_cast<std::size_t>(f)];
        if (v == kUnknown) return "the world has no value for " + n.observation;
        outcome = eval_.ValueName(v);
        k.values[static_cast<std::size_t>(f)] = v;
        eval_.Normalise(&k);
      }
      if (k.inconsistent) return "knowledge became inconsistent at node " + std::to_string(i);
      bool found = false;
      for (const auto& e : n.branches)
        if (e.outcome == outcome) {
          i = e.node;
          found = true;
          break;
        }
      if (!found) return "node " + std::to_string(i) + " has no branch for " + n.observation + " = " + outcome;
    }
  }

  std::vector<std::string> TracedValues(const KState& k) const {
    std::vector<std::string> out;
    for (int f : traced_) out.push_back(eval_.ValueName(k.values[static_cast<std::size_t>(f)]));
    return out;
  }

  Model model_;
  Evaluator eval_;
  const PlanTree& plan_;
  ValidateOptions options_;
  std::vector<int> traced_;
  std::vector<NodeTrace> trace_;
  std::vector<GroundAction> actions_;
  std::unordered_map<std::string, int> atom_by_name_, fterm_by_name_;
};

}  // namespace

ValidationResult ValidatePlan(const Task& task, const PlanTree& plan, const ExternRegistry& externs,
                              const ValidateOptions& options) {
  if (!task.domain) throw InvalidArgument("ValidatePlan: the task has no domain");
  Validator v(task, plan, externs, options);
  ValidationResult result = v.Run();
  result.trace = v.TakeTrace();
  return result;
}

}  // namespace kaboum::planner
