// Knowledge progression for replanning: the executed steps are applied with the planner's
// own knowledge semantics (Evaluator), and the resulting state is written back as the
// initial knowledge of a problem, so planning and validation from it need no new paths.

#include "kaboum/planner/replan.h"

#include <algorithm>
#include <map>
#include <unordered_map>

#include "model_internal.h"

namespace kaboum::planner {

namespace {

using internal::Evaluator;
using internal::KState;
using internal::kUnknown;
using internal::Model;

std::string StepText(const ExecutedStep& step) {
  if (step.kind == ExecutedStep::Kind::kObservation) return step.observation + " = " + step.outcome;
  std::string out = step.action + "(";
  for (std::size_t i = 0; i < step.arguments.size(); ++i) out += (i ? ", " : "") + step.arguments[i];
  return out + ")";
}

Term ObjectTerm(int object) {
  Term t;
  t.kind = Term::Kind::kObject;
  t.index = object;
  return t;
}

// The symbol index and object arguments of an atom id (or a function term id).
std::vector<Term> DecodedArgs(const Model& model, int id, bool fterm, int* symbol) {
  std::vector<int> args;
  if (fterm)
    model.DecodeFTerm(id, symbol, &args);
  else
    model.DecodeAtom(id, symbol, &args);
  std::vector<Term> out;
  for (int o : args) out.push_back(ObjectTerm(o));
  return out;
}

Term FunctionTerm(const Model& model, int fterm) {
  Term t;
  t.kind = Term::Kind::kFunction;
  t.args = DecodedArgs(model, fterm, true, &t.index);
  return t;
}

Atom PredicateAtom(const Model& model, int atom) {
  Atom a;
  a.kind = Atom::Kind::kPredicate;
  a.args = DecodedArgs(model, atom, false, &a.index);
  return a;
}

Effect AddEffect(Database database) {
  Effect e;
  e.kind = Effect::Kind::kAdd;
  e.database = database;
  return e;
}

class Progression {
 public:
  Progression(const Task& task, const ExternRegistry& externs)
      : task_(task), model_(task), eval_(model_, externs), state_(model_.initial_state()) {
    for (std::size_t i = 0; i < model_.actions().size(); ++i) {
      const auto& a = model_.actions()[i];
      action_index_[{a.schema, a.args}] = i;
    }
    for (int a = 0; a < model_.num_atoms(); ++a) atom_by_name_[model_.AtomName(a)] = a;
    for (int f = 0; f < model_.num_fterms(); ++f) fterm_by_name_[model_.FTermName(f)] = f;
  }

  ProgressResult Run(std::span<const ExecutedStep> steps) {
    ProgressResult result;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const ExecutedStep& step = steps[i];
      if (step.kind == ExecutedStep::Kind::kAction)
        DoAction(i, step);
      else if (Observe(i, step))
        result.revised.push_back(i);
    }
    result.task = WriteTask(&result.forgotten);
    return result;
  }

 private:
  [[noreturn]] void Fail(std::size_t i, const ExecutedStep& step, const std::string& what) const {
    throw InvalidArgument("ProgressTask: step " + std::to_string(i) + " '" + StepText(step) + "': " + what);
  }

  void DoAction(std::size_t i, const ExecutedStep& step) {
    const Domain& d = model_.domain();
    const int schema = d.FindAction(step.action);
    if (schema < 0) Fail(i, step, "unknown action '" + step.action + "'");
    const ActionDecl& decl = d.actions[static_cast<std::size_t>(schema)];
    if (static_cast<int>(step.arguments.size()) != decl.num_parameters)
      Fail(i, step, "expected " + std::to_string(decl.num_parameters) + " arguments, got " +
                        std::to_string(step.arguments.size()));
    std::vector<int> args;
    for (std::size_t k = 0; k < step.arguments.size(); ++k) {
      const int o = task_.FindObject(step.arguments[k]);
      if (o < 0) Fail(i, step, "unknown object '" + step.arguments[k] + "'");
      if (!d.IsSubtype(task_.object(static_cast<std::size_t>(o)).type, decl.variables[k].type))
        Fail(i, step, "argument '" + step.arguments[k] + "' is not of type '" +
                          d.types[static_cast<std::size_t>(decl.variables[k].type)].name + "'");
      args.push_back(o);
    }
    const auto it = action_index_.find({schema, args});
    const auto& action = model_.actions()[it == action_index_.end() ? 0 : it->second];
    if (it == action_index_.end() || !eval_.Applicable(action, state_))
      Fail(i, step, "its precondition is not known to hold after the steps before it");
    KState next = eval_.Apply(action, state_);
    if (next.inconsistent) Fail(i, step, "its effects make the knowledge inconsistent");
    state_ = std::move(next);
  }

  // Returns true if the observation revised what was known.
  bool Observe(std::size_t i, const ExecutedStep& step) {
    if (const auto it = atom_by_name_.find(step.observation); it != atom_by_name_.end()) {
      if (step.outcome != "true" && step.outcome != "false")
        Fail(i, step, "an atom's outcome must be 'true' or 'false'");
      const int atom = it->second;
      const bool value = step.outcome == "true";
      KState c = state_;
      if (!(value ? eval_.KnownFalse(c, atom) : eval_.KnownTrue(c, atom))) {
        eval_.SetKnown(&c, atom, value);
        eval_.Normalise(&c);
        if (!c.inconsistent) {
          state_ = std::move(c);
          return false;
        }
      }
      // Revision: drop every constraint on the atom, then learn the observed value.
      c = state_;
      std::erase_if(c.kx, [&](const std::vector<int>& g) { return std::ranges::find(g, atom) != g.end(); });
      std::erase_if(c.clauses, [&](const std::vector<int>& cl) {
        return std::ranges::any_of(cl, [&](int lit) { return lit / 2 == atom; });
      });
      eval_.SetKnown(&c, atom, value);
      eval_.Normalise(&c);
      if (c.inconsistent) Fail(i, step, "the outcome contradicts the knowledge even after revision");
      state_ = std::move(c);
      return true;
    }
    const auto it = fterm_by_name_.find(step.observation);
    if (it == fterm_by_name_.end())
      Fail(i, step, "'" + step.observation + "' is not a ground atom or function term of the task");
    const int ft = it->second;
    const int object = task_.FindObject(step.outcome);
    if (object >= 0 && !model_.domain().IsSubtype(task_.object(static_cast<std::size_t>(object)).type,
                                                   model_.fterm_value_type(ft)))
      Fail(i, step, "'" + step.outcome + "' is not a value of the function's type");
    const int v = object >= 0 ? object : eval_.InternValue(step.outcome);
    auto& slot = state_.values[static_cast<std::size_t>(ft)];
    const bool revised = slot != kUnknown && slot != v;
    slot = v;
    eval_.Normalise(&state_);
    return revised;
  }

  Task WriteTask(std::vector<std::string>* forgotten) const {
    Task out;
    out.domain = task_.domain;
    out.problem = task_.problem;
    Problem& p = out.problem;
    p.init.clear();
    p.clauses.clear();
    p.hidden_worlds.clear();
    for (int a = 0; a < model_.num_atoms(); ++a) {
      const bool t = eval_.KnownTrue(state_, a), f = eval_.KnownFalse(state_, a);
      if (t || f) {
        Effect e = AddEffect(Database::kKf);
        e.atom = PredicateAtom(model_, a);
        e.positive = t;
        p.init.push_back(std::move(e));
      } else if (eval_.InKw(state_, a)) {
        Effect e = AddEffect(Database::kKw);
        e.atom = PredicateAtom(model_, a);
        p.init.push_back(std::move(e));
      }
    }
    // A value an extern issued (a state symbol, paper §6) becomes an object of the
    // function's value type, declared after the task's objects in first-use order.
    std::map<int, int> issued;  // value id -> object index in `out`
    for (int ft = 0; ft < model_.num_fterms(); ++ft) {
      int v = state_.values[static_cast<std::size_t>(ft)];
      if (v != kUnknown && v >= model_.num_objects()) {
        const int type = model_.fterm_value_type(ft);
        if (type < 0) {
          forgotten->push_back(model_.FTermName(ft));
          v = kUnknown;
        } else {
          auto [it, fresh] = issued.emplace(v, static_cast<int>(out.num_objects()));
          if (fresh) p.objects.push_back({eval_.ValueName(v), type});
          v = it->second;
        }
      }
      if (v != kUnknown) {
        Effect e = AddEffect(Database::kKf);
        e.atom.kind = Atom::Kind::kEquals;
        e.atom.args = {FunctionTerm(model_, ft), ObjectTerm(v)};
        p.init.push_back(std::move(e));
        continue;
      }
      if (eval_.InKv(state_, ft)) {
        Effect e = AddEffect(Database::kKv);
        e.term = FunctionTerm(model_, ft);
        p.init.push_back(std::move(e));
      }
    }
    for (const auto& group : state_.kx) {
      Effect e = AddEffect(Database::kKx);
      for (int a : group) e.oneof.push_back(PredicateAtom(model_, a));
      p.init.push_back(std::move(e));
    }
    for (const auto& clause : state_.clauses) {
      std::vector<std::pair<Atom, bool>> lits;
      for (int lit : clause) lits.emplace_back(PredicateAtom(model_, lit / 2), (lit & 1) == 0);
      p.clauses.push_back(std::move(lits));
    }
    return out;
  }

  const Task& task_;
  Model model_;
  Evaluator eval_;
  KState state_;
  std::map<std::pair<int, std::vector<int>>, std::size_t> action_index_;
  std::unordered_map<std::string, int> atom_by_name_, fterm_by_name_;
};

}  // namespace

ProgressResult ProgressTask(const Task& task, std::span<const ExecutedStep> steps,
                            const ExternRegistry& externs) {
  if (!task.domain) throw InvalidArgument("ProgressTask: the task has no domain");
  Progression progression(task, externs);
  return progression.Run(steps);
}

}  // namespace kaboum::planner
