#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner::internal {

std::size_t KState::Hash() const {
  std::uint64_t h = 0x9e3779b97f4a7c15ULL;
  const auto mix = [&h](std::uint64_t v) {
    h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  };
  for (std::uint64_t w : bits) mix(w);
  for (std::int32_t v : values) mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(v)));
  for (const auto& g : kx) {
    mix(g.size());
    for (int a : g) mix(static_cast<std::uint64_t>(a));
  }
  mix(0xc1a05e);
  for (const auto& g : clauses) {
    mix(g.size());
    for (int a : g) mix(static_cast<std::uint64_t>(a));
  }
  return static_cast<std::size_t>(h);
}

namespace {

// Marks predicates and functions that some effect (or initial Kw / Kv / Kx) may change.
void MarkConditionAtoms(const Formula& f, std::vector<char>* preds) {
  if ((f.kind == Formula::Kind::kKnow || f.kind == Formula::Kind::kKnowWhether) &&
      f.atom.kind == Atom::Kind::kPredicate)
    (*preds)[static_cast<std::size_t>(f.atom.index)] = 1;
  for (const auto& c : f.children) MarkConditionAtoms(c, preds);
}

void MarkChanged(const Effect& e, std::vector<char>* preds, std::vector<char>* funcs) {
  // A world condition that is unknown leaves clauses linking it to the effect's literals,
  // so observing those literals can teach the condition's atoms: they are not static.
  if (e.kind == Effect::Kind::kWhen && e.world_condition) MarkConditionAtoms(e.condition, preds);
  switch (e.kind) {
    case Effect::Kind::kWhen:
    case Effect::Kind::kForall:
      for (const auto& c : e.children) MarkChanged(c, preds, funcs);
      return;
    default:
      break;
  }
  switch (e.database) {
    case Database::kKf:
    case Database::kKw:
      if (e.atom.kind == Atom::Kind::kPredicate) (*preds)[static_cast<std::size_t>(e.atom.index)] = 1;
      if (e.atom.kind == Atom::Kind::kEquals && e.atom.args[0].kind == Term::Kind::kFunction)
        (*funcs)[static_cast<std::size_t>(e.atom.args[0].index)] = 1;
      break;
    case Database::kKv:
      if (e.term.kind == Term::Kind::kFunction) (*funcs)[static_cast<std::size_t>(e.term.index)] = 1;
      break;
    case Database::kKx:
      for (const auto& a : e.oneof) (*preds)[static_cast<std::size_t>(a.index)] = 1;
      break;
  }
}

void CollectExternsOf(const Term& t, std::vector<int>* out) {
  if (t.kind == Term::Kind::kExtern) out->push_back(t.index);
  for (const auto& a : t.args) CollectExternsOf(a, out);
}
void CollectExternsOf(const Atom& a, std::vector<int>* out) {
  if (a.kind == Atom::Kind::kExtern) out->push_back(a.index);
  for (const auto& t : a.args) CollectExternsOf(t, out);
}
void CollectExternsOf(const Formula& f, std::vector<int>* out) {
  CollectExternsOf(f.atom, out);
  CollectExternsOf(f.term, out);
  for (const auto& c : f.children) CollectExternsOf(c, out);
}
void CollectExternsOf(const Effect& e, std::vector<int>* out) {
  CollectExternsOf(e.atom, out);
  CollectExternsOf(e.term, out);
  CollectExternsOf(e.condition, out);
  for (const auto& c : e.children) CollectExternsOf(c, out);
}

bool CallsExtern(const GTerm& t) {
  if (t.kind == GTerm::Kind::kExtern) return true;
  for (const auto& a : t.args)
    if (CallsExtern(a)) return true;
  return false;
}
bool CallsExtern(const GFormula& f) {
  if (f.kind == GFormula::Kind::kExtern) return true;
  for (const auto& a : f.args)
    if (CallsExtern(a)) return true;
  for (const auto& c : f.children)
    if (CallsExtern(c)) return true;
  return false;
}

bool IsTrue(const GFormula& f) { return f.kind == GFormula::Kind::kTrue; }
bool IsFalse(const GFormula& f) { return f.kind == GFormula::Kind::kFalse; }
GFormula Constant(bool v) {
  GFormula f;
  f.kind = v ? GFormula::Kind::kTrue : GFormula::Kind::kFalse;
  return f;
}

}  // namespace

Model::Model(const Task& task) : task_(&task) {
  const Domain& d = domain();
  const int n_obj = num_objects();
  type_objects_.assign(d.types.size(), {});
  position_in_type_.assign(d.types.size(), std::vector<int>(static_cast<std::size_t>(n_obj), -1));
  for (int o = 0; o < n_obj; ++o)
    for (std::size_t t = 0; t < d.types.size(); ++t)
      if (d.IsSubtype(task.object(static_cast<std::size_t>(o)).type, static_cast<int>(t))) {
        position_in_type_[t][static_cast<std::size_t>(o)] = static_cast<int>(type_objects_[t].size());
        type_objects_[t].push_back(o);
      }
  const auto count = [&](const std::vector<int>& types) {
    std::uint64_t n = 1;
    for (int t : types) {
      n *= type_objects_[static_cast<std::size_t>(t)].size();
      if (n > (1u << 26))
        throw InvalidArgument("grounding: too many ground atoms/terms (more than 2^26) for '" +
                              d.name + "'");
    }
    return static_cast<int>(n);
  };
  for (const auto& p : d.predicates) {
    pred_offset_.push_back(num_atoms_);
    num_atoms_ += count(p.parameter_types);
  }
  for (const auto& f : d.functions) {
    func_offset_.push_back(num_fterms_);
    num_fterms_ += count(f.parameter_types);
  }
  words_ = static_cast<std::size_t>((std::max(num_atoms_, num_fterms_) + 63) / 64);
  if (words_ == 0) words_ = 1;
  ComputeStatics();
  CollectExterns();

  // Initial knowledge.
  const ExternRegistry no_externs;
  Evaluator eval(*this, no_externs);
  init_ = eval.EmptyState();
  std::vector<int> binding(task.problem.goal_variables.size(), -1);
  std::vector<GEffect> effects;
  for (const auto& e : task.problem.init) GroundEffect(e, binding, &effects);
  eval.ApplyEffects(effects, init_, &init_);
  for (const auto& clause : task.problem.clauses) {
    std::vector<int> lits;
    for (const auto& [atom, positive] : clause) {
      std::vector<int> consts;
      for (const auto& t : atom.args) consts.push_back(t.index);
      const int id = AtomId(atom.index, consts);
      if (id < 0) throw InvalidArgument("initial clause: an atom's argument has the wrong type");
      lits.push_back(id * 2 + (positive ? 0 : 1));
    }
    std::sort(lits.begin(), lits.end());
    lits.erase(std::unique(lits.begin(), lits.end()), lits.end());
    init_.clauses.push_back(std::move(lits));
  }
  eval.Normalise(&init_);

  GroundActions();
  std::vector<int> goal_binding(task.problem.goal_variables.size(), -1);
  goal_ = GroundFormula(task.problem.goal, goal_binding);
}

void Model::ComputeStatics() {
  const Domain& d = domain();
  std::vector<char> preds(d.predicates.size(), 0), funcs(d.functions.size(), 0);
  for (const auto& a : d.actions)
    for (const auto& e : a.effects) MarkChanged(e, &preds, &funcs);
  for (const auto& e : task_->problem.init)
    if (e.database != Database::kKf) MarkChanged(e, &preds, &funcs);
  for (const auto& clause : task_->problem.clauses)
    for (const auto& lit : clause) preds[static_cast<std::size_t>(lit.first.index)] = 1;
  static_pred_.resize(preds.size());
  static_func_.resize(funcs.size());
  for (std::size_t i = 0; i < preds.size(); ++i) static_pred_[i] = !preds[i];
  for (std::size_t i = 0; i < funcs.size(); ++i) static_func_[i] = !funcs[i];
}

void Model::CollectExterns() {
  for (const auto& a : domain().actions) {
    CollectExternsOf(a.precondition, &used_externs_);
    for (const auto& e : a.effects) CollectExternsOf(e, &used_externs_);
  }
  CollectExternsOf(task_->problem.goal, &used_externs_);
  std::sort(used_externs_.begin(), used_externs_.end());
  used_externs_.erase(std::unique(used_externs_.begin(), used_externs_.end()), used_externs_.end());
}

int Model::fterm_value_type(int fterm) const {
  int func;
  std::vector<int> args;
  DecodeFTerm(fterm, &func, &args);
  return domain().functions[static_cast<std::size_t>(func)].value_type;
}

int Model::GroundIndex(const std::vector<int>& types, const std::vector<int>& args) const {
  if (args.size() != types.size()) return -1;
  int id = 0;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const auto t = static_cast<std::size_t>(types[i]);
    if (args[i] < 0 || args[i] >= num_objects()) return -1;
    const int pos = position_in_type_[t][static_cast<std::size_t>(args[i])];
    if (pos < 0) return -1;
    id = id * static_cast<int>(type_objects_[t].size()) + pos;
  }
  return id;
}

int Model::AtomId(int pred, const std::vector<int>& args) const {
  const int id = GroundIndex(domain().predicates[static_cast<std::size_t>(pred)].parameter_types, args);
  return id < 0 ? -1 : pred_offset_[static_cast<std::size_t>(pred)] + id;
}

int Model::FTermId(int func, const std::vector<int>& args) const {
  const int id = GroundIndex(domain().functions[static_cast<std::size_t>(func)].parameter_types, args);
  return id < 0 ? -1 : func_offset_[static_cast<std::size_t>(func)] + id;
}

namespace {
void Decode(int id, const std::vector<int>& offsets, const std::vector<int>& types,
            const std::vector<std::vector<int>>& type_objects, int index, std::vector<int>* args) {
  int rest = id - offsets[static_cast<std::size_t>(index)];
  args->assign(types.size(), -1);
  for (std::size_t k = types.size(); k-- > 0;) {
    const auto& objs = type_objects[static_cast<std::size_t>(types[k])];
    const int n = static_cast<int>(objs.size());
    (*args)[k] = objs[static_cast<std::size_t>(rest % n)];
    rest /= n;
  }
}
}  // namespace

void Model::DecodeAtom(int atom, int* pred, std::vector<int>* args) const {
  const auto it = std::upper_bound(pred_offset_.begin(), pred_offset_.end(), atom);
  // The last predicate whose offset is <= atom owns it (empty predicates share offsets).
  const int p = static_cast<int>(it - pred_offset_.begin()) - 1;
  KABOUM_DEMAND(p >= 0);
  *pred = p;
  Decode(atom, pred_offset_, domain().predicates[static_cast<std::size_t>(p)].parameter_types,
         type_objects_, p, args);
}

void Model::DecodeFTerm(int fterm, int* func, std::vector<int>* args) const {
  const auto it = std::upper_bound(func_offset_.begin(), func_offset_.end(), fterm);
  const int f = static_cast<int>(it - func_offset_.begin()) - 1;
  KABOUM_DEMAND(f >= 0);
  *func = f;
  Decode(fterm, func_offset_, domain().functions[static_cast<std::size_t>(f)].parameter_types,
         type_objects_, f, args);
}

namespace {
std::string Call(const std::string& name, const std::vector<int>& args, const Task& task) {
  if (args.empty()) return name;
  std::string out = name + "(";
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (i) out += ", ";
    out += task.object(static_cast<std::size_t>(args[i])).name;
  }
  return out + ")";
}
}  // namespace

std::string Model::AtomName(int atom) const {
  int p;
  std::vector<int> args;
  DecodeAtom(atom, &p, &args);
  return Call(domain().predicates[static_cast<std::size_t>(p)].name, args, *task_);
}

std::string Model::FTermName(int fterm) const {
  int f;
  std::vector<int> args;
  DecodeFTerm(fterm, &f, &args);
  return Call(domain().functions[static_cast<std::size_t>(f)].name, args, *task_);
}

std::string Model::ActionName(const GroundAction& a) const {
  std::string out = domain().actions[static_cast<std::size_t>(a.schema)].name + "(";
  for (std::size_t i = 0; i < a.args.size(); ++i) {
    if (i) out += ", ";
    out += task_->object(static_cast<std::size_t>(a.args[i])).name;
  }
  return out + ")";
}

GTerm Model::GroundTerm(const Term& t, const std::vector<int>& binding) const {
  GTerm g;
  switch (t.kind) {
    case Term::Kind::kVariable:
      g.kind = GTerm::Kind::kConst;
      g.index = binding[static_cast<std::size_t>(t.index)];
      KABOUM_DEMAND(g.index >= 0);
      return g;
    case Term::Kind::kObject:
      g.kind = GTerm::Kind::kConst;
      g.index = t.index;
      return g;
    case Term::Kind::kFunction: {
      std::vector<int> consts;
      bool all_const = true;
      for (const auto& a : t.args) {
        g.args.push_back(GroundTerm(a, binding));
        if (g.args.back().kind == GTerm::Kind::kConst)
          consts.push_back(g.args.back().index);
        else
          all_const = false;
      }
      if (all_const) {
        g.kind = GTerm::Kind::kFTerm;
        g.index = FTermId(t.index, consts);
        g.args.clear();
        KABOUM_DEMAND(g.index >= 0);
        // A static function's value is its initial value, when known.
        if (static_func_[static_cast<std::size_t>(t.index)] && !init_.values.empty() &&
            init_.values[static_cast<std::size_t>(g.index)] != kUnknown &&
            init_.values[static_cast<std::size_t>(g.index)] < num_objects()) {
          g.kind = GTerm::Kind::kConst;
          g.index = init_.values[static_cast<std::size_t>(g.index)];
        }
      } else {
        g.kind = GTerm::Kind::kFunc;
        g.index = t.index;
      }
      return g;
    }
    case Term::Kind::kExtern:
      g.kind = GTerm::Kind::kExtern;
      g.index = t.index;
      g.cached = t.cached;
      for (const auto& a : t.args) g.args.push_back(GroundTerm(a, binding));
      return g;
  }
  return g;
}

GFormula Model::GroundFormula(const Formula& f, std::vector<int>& binding) const {
  GFormula g;
  switch (f.kind) {
    case Formula::Kind::kTrue:
      return Constant(true);
    case Formula::Kind::kFalse:
      return Constant(false);
    case Formula::Kind::kNot: {
      GFormula c = GroundFormula(f.children[0], binding);
      if (IsTrue(c)) return Constant(false);
      if (IsFalse(c)) return Constant(true);
      g.kind = GFormula::Kind::kNot;
      g.children.push_back(std::move(c));
      return g;
    }
    case Formula::Kind::kAnd:
    case Formula::Kind::kOr:
    case Formula::Kind::kForall:
    case Formula::Kind::kExists: {
      const bool conj = f.kind == Formula::Kind::kAnd || f.kind == Formula::Kind::kForall;
      g.kind = conj ? GFormula::Kind::kAnd : GFormula::Kind::kOr;
      std::vector<GFormula> parts;
      if (f.kind == Formula::Kind::kAnd || f.kind == Formula::Kind::kOr) {
        for (const auto& c : f.children) parts.push_back(GroundFormula(c, binding));
      } else {
        auto& slot = binding[static_cast<std::size_t>(f.variable)];
        for (int o : type_objects_[static_cast<std::size_t>(f.type)]) {
          slot = o;
          parts.push_back(GroundFormula(f.children[0], binding));
        }
        slot = -1;
      }
      for (auto& p : parts) {
        if (conj && IsFalse(p)) return Constant(false);
        if (!conj && IsTrue(p)) return Constant(true);
        if ((conj && IsTrue(p)) || (!conj && IsFalse(p))) continue;
        if (p.kind == g.kind) {
          for (auto& pc : p.children) g.children.push_back(std::move(pc));
        } else {
          g.children.push_back(std::move(p));
        }
      }
      if (g.children.empty()) return Constant(conj);
      // Knowledge tests first, extern calls (geometry, in the TAMP binding) last: & and |
      // stop at the first part that decides them, so most calls are never made.
      std::stable_partition(g.children.begin(), g.children.end(),
                            [](const GFormula& c) { return !CallsExtern(c); });
      if (g.children.size() == 1) return std::move(g.children[0]);
      return g;
    }
    case Formula::Kind::kKnow:
    case Formula::Kind::kKnowWhether: {
      const bool kw = f.kind == Formula::Kind::kKnowWhether;
      const Atom& atom = f.atom;
      std::vector<GTerm> args;
      for (const auto& a : atom.args) args.push_back(GroundTerm(a, binding));
      if (atom.kind == Atom::Kind::kExtern) {
        g.kind = GFormula::Kind::kExtern;
        g.index = atom.index;
        g.cached = atom.cached;
        g.args = std::move(args);
        g.positive = f.positive;
        if (kw) {  // an extern's answer is always known once its arguments are
          g.kind = GFormula::Kind::kExtern;
          GFormula either;
          either.kind = GFormula::Kind::kOr;
          GFormula neg = g;
          neg.positive = false;
          g.positive = true;
          either.children.push_back(g);
          either.children.push_back(neg);
          return either;
        }
        return g;
      }
      if (atom.kind == Atom::Kind::kEquals) {
        if (kw) {
          g.kind = GFormula::Kind::kTrue;  // unreachable: the parser rejects Kw(t = t)
          return g;
        }
        if (args[0].kind == GTerm::Kind::kConst && args[1].kind == GTerm::Kind::kConst)
          return Constant((args[0].index == args[1].index) == f.positive);
        // Equality is symmetric: a constant goes right, so "loc = f(x)" and "f(x) = loc"
        // are one query for the applicability filter and the heuristic.
        if (args[0].kind == GTerm::Kind::kConst) std::swap(args[0], args[1]);
        g.kind = GFormula::Kind::kEq;
        g.positive = f.positive;
        g.args = std::move(args);
        return g;
      }
      bool all_const = true;
      std::vector<int> consts;
      for (const auto& a : args) {
        if (a.kind == GTerm::Kind::kConst)
          consts.push_back(a.index);
        else
          all_const = false;
      }
      g.positive = f.positive;
      if (!all_const) {
        g.kind = kw ? GFormula::Kind::kKwDyn : GFormula::Kind::kLitDyn;
        g.index = atom.index;
        g.args = std::move(args);
        return g;
      }
      g.kind = kw ? GFormula::Kind::kKw : GFormula::Kind::kLit;
      g.index = AtomId(atom.index, consts);
      if (g.index < 0) return Constant(false);  // an argument outside the parameter's type
      if (static_pred_[static_cast<std::size_t>(atom.index)] && !init_.bits.empty()) {
        const std::size_t t = static_cast<std::size_t>(g.index);
        const std::size_t fo = words_ * 64 + t;
        const bool known_true = (init_.bits[t >> 6] >> (t & 63)) & 1;
        const bool known_false = (init_.bits[fo >> 6] >> (fo & 63)) & 1;
        if (kw) return Constant(known_true || known_false);
        return Constant(f.positive ? known_true : known_false);
      }
      return g;
    }
    case Formula::Kind::kKnowValue: {
      g.kind = GFormula::Kind::kKv;
      g.args.push_back(GroundTerm(f.term, binding));
      if (g.args[0].kind == GTerm::Kind::kConst) return Constant(true);
      return g;
    }
  }
  return g;
}

void Model::GroundEffect(const Effect& e, std::vector<int>& binding, std::vector<GEffect>* out) const {
  if (e.kind == Effect::Kind::kForall) {
    auto& slot = binding[static_cast<std::size_t>(e.variable)];
    for (int o : type_objects_[static_cast<std::size_t>(e.type)]) {
      slot = o;
      GroundEffect(e.children[0], binding, out);
    }
    slot = -1;
    return;
  }
  if (e.kind == Effect::Kind::kWhen && e.world_condition) {
    GFormula cond = GroundFormula(e.condition, binding);
    if (IsFalse(cond)) return;
    if (IsTrue(cond)) {
      GroundEffect(e.children[0], binding, out);
      return;
    }
    GEffect w;
    w.kind = GEffect::Kind::kWhenWorld;
    const auto add_literal = [&](const GFormula& f) {
      if (f.kind != GFormula::Kind::kLit)
        throw InvalidArgument("unsupported construct: a PDDL when-condition must be a conjunction of literals");
      w.condition_literals.push_back(f.index * 2 + (f.positive ? 0 : 1));
    };
    if (cond.kind == GFormula::Kind::kAnd)
      for (const auto& c : cond.children) add_literal(c);
    else
      add_literal(cond);
    w.condition = std::move(cond);
    GroundEffect(e.children[0], binding, &w.children);
    for (const auto& c : w.children)
      if (c.kind != GEffect::Kind::kKf)
        throw InvalidArgument("unsupported construct: a PDDL when-effect must add or delete literals");
    if (!w.children.empty()) out->push_back(std::move(w));
    return;
  }
  if (e.kind == Effect::Kind::kWhen) {
    GFormula cond = GroundFormula(e.condition, binding);
    if (IsFalse(cond)) return;
    if (IsTrue(cond)) {
      GroundEffect(e.children[0], binding, out);
      return;
    }
    GEffect w;
    w.kind = GEffect::Kind::kWhen;
    w.condition = std::move(cond);
    GroundEffect(e.children[0], binding, &w.children);
    if (!w.children.empty()) out->push_back(std::move(w));
    return;
  }
  GEffect g;
  g.add = e.kind == Effect::Kind::kAdd;
  g.positive = e.positive;
  const auto ground_atom = [&](const Atom& atom, GEffect* into) {
    std::vector<int> consts;
    bool all_const = true;
    for (const auto& a : atom.args) {
      into->args.push_back(GroundTerm(a, binding));
      if (into->args.back().kind == GTerm::Kind::kConst)
        consts.push_back(into->args.back().index);
      else
        all_const = false;
    }
    if (all_const) {
      into->index = AtomId(atom.index, consts);
      into->args.clear();
      return into->index >= 0;
    }
    into->kind = GEffect::Kind::kKfDyn;
    into->index = atom.index;
    return true;
  };
  switch (e.database) {
    case Database::kKf:
      if (e.atom.kind == Atom::Kind::kEquals) {
        g.kind = g.add ? GEffect::Kind::kAssign : GEffect::Kind::kUnassign;
        g.args.push_back(GroundTerm(e.atom.args[0], binding));
        g.args.push_back(GroundTerm(e.atom.args[1], binding));
        // GroundTerm folds static functions to constants; an assignment needs the fterm.
        if (g.args[0].kind == GTerm::Kind::kConst) {
          std::vector<int> consts;
          for (const auto& a : e.atom.args[0].args) consts.push_back(GroundTerm(a, binding).index);
          g.args[0].kind = GTerm::Kind::kFTerm;
          g.args[0].index = FTermId(e.atom.args[0].index, consts);
        }
      } else {
        g.kind = GEffect::Kind::kKf;
        if (!ground_atom(e.atom, &g)) return;
      }
      break;
    case Database::kKw:
      g.kind = GEffect::Kind::kKw;
      if (!ground_atom(e.atom, &g)) return;
      if (g.kind == GEffect::Kind::kKfDyn)
        throw InvalidArgument("unsupported construct: Kw effect whose arguments are function terms");
      g.kind = GEffect::Kind::kKw;
      break;
    case Database::kKv:
      g.kind = GEffect::Kind::kKv;
      g.args.push_back(GroundTerm(e.term, binding));
      if (g.args[0].kind == GTerm::Kind::kConst) {  // static function: keep the fterm
        std::vector<int> consts;
        for (const auto& a : e.term.args) consts.push_back(GroundTerm(a, binding).index);
        g.args[0].kind = GTerm::Kind::kFTerm;
        g.args[0].index = FTermId(e.term.index, consts);
      }
      break;
    case Database::kKx:
      g.kind = GEffect::Kind::kKx;
      for (const auto& a : e.oneof) {
        GEffect tmp;
        if (!ground_atom(a, &tmp) || tmp.kind == GEffect::Kind::kKfDyn)
          throw InvalidArgument("unsupported construct: oneof over function-term arguments");
        g.oneof.push_back(tmp.index);
      }
      break;
  }
  out->push_back(std::move(g));
}

void Model::GroundActions() {
  const Domain& d = domain();
  for (std::size_t s = 0; s < d.actions.size(); ++s) {
    const ActionDecl& a = d.actions[s];
    std::vector<int> binding(a.variables.size(), -1);
    const std::size_t n = static_cast<std::size_t>(a.num_parameters);
    std::function<void(std::size_t)> rec = [&](std::size_t k) {
      if (k == n) {
        GroundAction g;
        g.schema = static_cast<int>(s);
        g.args.assign(binding.begin(), binding.begin() + static_cast<long>(n));
        g.pre = GroundFormula(a.precondition, binding);
        if (IsFalse(g.pre)) return;
        for (const auto& e : a.effects) GroundEffect(e, binding, &g.effects);
        const auto collect = [&g](const GFormula& f) {
          if (f.kind == GFormula::Kind::kLit) (f.positive ? g.need_true : g.need_false).push_back(f.index);
          if (f.kind == GFormula::Kind::kEq && f.positive && f.args[0].kind == GTerm::Kind::kFTerm &&
              f.args[1].kind == GTerm::Kind::kConst)
            g.need_value.push_back({f.args[0].index, f.args[1].index});
          if (f.kind == GFormula::Kind::kEq && f.positive && f.args[1].kind == GTerm::Kind::kFTerm &&
              f.args[0].kind == GTerm::Kind::kConst)
            g.need_value.push_back({f.args[1].index, f.args[0].index});
        };
        if (g.pre.kind == GFormula::Kind::kAnd)
          for (const auto& c : g.pre.children) collect(c);
        else
          collect(g.pre);
        actions_.push_back(std::move(g));
        return;
      }
      for (int o : type_objects_[static_cast<std::size_t>(a.variables[k].type)]) {
        binding[k] = o;
        rec(k + 1);
      }
      binding[k] = -1;
    };
    rec(0);
  }
  // Atoms and fterms that can be sensed (for validation worlds).
  std::function<void(const std::vector<GEffect>&)> scan = [&](const std::vector<GEffect>& effects) {
    for (const auto& e : effects) {
      if (e.kind == GEffect::Kind::kKw && e.add) sensed_atoms_.push_back(e.index);
      if (e.kind == GEffect::Kind::kKv && e.add && e.args[0].kind == GTerm::Kind::kFTerm)
        sensed_fterms_.push_back(e.args[0].index);
      if (e.kind == GEffect::Kind::kWhen) scan(e.children);
    }
  };
  for (const auto& a : actions_) scan(a.effects);
  std::sort(sensed_atoms_.begin(), sensed_atoms_.end());
  sensed_atoms_.erase(std::unique(sensed_atoms_.begin(), sensed_atoms_.end()), sensed_atoms_.end());
  std::sort(sensed_fterms_.begin(), sensed_fterms_.end());
  sensed_fterms_.erase(std::unique(sensed_fterms_.begin(), sensed_fterms_.end()), sensed_fterms_.end());
}

// ---------------------------------------------------------------------------------------
// Evaluator

Evaluator::Evaluator(const Model& model, const ExternRegistry& externs)
    : model_(&model), externs_(&externs) {}

KState Evaluator::EmptyState() const {
  KState s;
  s.bits.assign(4 * model_->words(), 0);
  s.values.assign(static_cast<std::size_t>(model_->num_fterms()), kUnknown);
  return s;
}

bool Evaluator::InKv(const KState& s, int fterm) const { return Bit(s, 3, fterm); }
void Evaluator::SetKnown(KState* s, int atom, bool value) const {
  SetBit(s, value ? 0 : 1, atom, true);
  SetBit(s, value ? 1 : 0, atom, false);
}
void Evaluator::Forget(KState* s, int atom, bool value) const { SetBit(s, value ? 0 : 1, atom, false); }
void Evaluator::SetKw(KState* s, int atom, bool on) const { SetBit(s, 2, atom, on); }
void Evaluator::SetKv(KState* s, int fterm, bool on) const { SetBit(s, 3, fterm, on); }

const std::string& Evaluator::ValueName(int value) const {
  if (value >= 0 && value < model_->num_objects())
    return model_->task().object(static_cast<std::size_t>(value)).name;
  static const std::string unknown = "<unknown>";
  const int extra = value - model_->num_objects();
  if (extra >= 0 && extra < static_cast<int>(extra_values_.size()))
    return extra_values_[static_cast<std::size_t>(extra)];
  return unknown;
}

int Evaluator::InternValue(const std::string& name) {
  const int o = model_->task().FindObject(name);
  if (o >= 0) return o;
  auto it = value_ids_.find(name);
  if (it != value_ids_.end()) return it->second;
  const int id = model_->num_objects() + static_cast<int>(extra_values_.size());
  extra_values_.push_back(name);
  value_ids_.emplace(name, id);
  return id;
}

int Evaluator::CallExtern(int ext, bool cached, const std::vector<GTerm>& args, const KState& s,
                          bool* ok) {
  std::vector<std::string> names;
  names.reserve(args.size());
  for (const auto& a : args) {
    const int v = Value(a, s);
    if (v == kUnknown) {
      *ok = false;
      return kUnknown;
    }
    names.push_back(ValueName(v));
  }
  const auto& decl = model_->domain().externs[static_cast<std::size_t>(ext)];
  bool hit = false;
  const ExternValue result = externs_->Call(decl.name, names, cached, &hit);
  auto& st = stats_[decl.name];
  if (hit)
    ++st.cache_hits;
  else
    ++st.calls;
  *ok = true;
  if (decl.returns_truth()) {
    if (result.kind != ExternValue::Kind::kTruth)
      throw InvalidArgument("extern '" + decl.name + "' is declared ': bool' but returned the term '" +
                            result.AsTermName() + "'");
    return result.truth ? 1 : 0;
  }
  if (result.kind == ExternValue::Kind::kTruth)
    throw InvalidArgument("extern '" + decl.name + "' should return a term but returned a truth value");
  return InternValue(result.AsTermName());
}

int Evaluator::Value(const GTerm& t, const KState& s) {
  switch (t.kind) {
    case GTerm::Kind::kConst:
      return t.index;
    case GTerm::Kind::kFTerm:
      return s.values[static_cast<std::size_t>(t.index)];
    case GTerm::Kind::kFunc: {
      std::vector<int> args;
      for (const auto& a : t.args) {
        const int v = Value(a, s);
        if (v == kUnknown || v >= model_->num_objects()) return kUnknown;
        args.push_back(v);
      }
      const int id = model_->FTermId(t.index, args);
      return id < 0 ? kUnknown : s.values[static_cast<std::size_t>(id)];
    }
    case GTerm::Kind::kExtern: {
      bool ok = false;
      const int v = CallExtern(t.index, t.cached, t.args, s, &ok);
      return ok ? v : kUnknown;
    }
  }
  return kUnknown;
}

bool Evaluator::Holds(const GFormula& f, const KState& s) {
  switch (f.kind) {
    case GFormula::Kind::kTrue:
      return true;
    case GFormula::Kind::kFalse:
      return false;
    case GFormula::Kind::kLit:
      return f.positive ? KnownTrue(s, f.index) : KnownFalse(s, f.index);
    case GFormula::Kind::kKw:
      return InKw(s, f.index) || KnownTrue(s, f.index) || KnownFalse(s, f.index);
    case GFormula::Kind::kLitDyn:
    case GFormula::Kind::kKwDyn: {
      std::vector<int> args;
      for (const auto& a : f.args) {
        const int v = Value(a, s);
        if (v == kUnknown || v >= model_->num_objects()) return false;
        args.push_back(v);
      }
      const int atom = model_->AtomId(f.index, args);
      if (atom < 0) return false;
      if (f.kind == GFormula::Kind::kKwDyn)
        return InKw(s, atom) || KnownTrue(s, atom) || KnownFalse(s, atom);
      return f.positive ? KnownTrue(s, atom) : KnownFalse(s, atom);
    }
    case GFormula::Kind::kKv: {
      const GTerm& t = f.args[0];
      if (t.kind == GTerm::Kind::kFTerm)
        return InKv(s, t.index) || s.values[static_cast<std::size_t>(t.index)] != kUnknown;
      if (t.kind == GTerm::Kind::kFunc) {
        std::vector<int> args;
        for (const auto& a : t.args) {
          const int v = Value(a, s);
          if (v == kUnknown || v >= model_->num_objects()) return false;
          args.push_back(v);
        }
        const int id = model_->FTermId(t.index, args);
        return id >= 0 && (InKv(s, id) || s.values[static_cast<std::size_t>(id)] != kUnknown);
      }
      return Value(t, s) != kUnknown;
    }
    case GFormula::Kind::kEq: {
      const int a = Value(f.args[0], s);
      if (a == kUnknown) return false;
      const int b = Value(f.args[1], s);
      if (b == kUnknown) return false;
      return (a == b) == f.positive;
    }
    case GFormula::Kind::kExtern: {
      bool ok = false;
      const int v = CallExtern(f.index, f.cached, f.args, s, &ok);
      return ok && (v == 1) == f.positive;
    }
    case GFormula::Kind::kNot:
      return !Holds(f.children[0], s);
    case GFormula::Kind::kAnd:
      for (const auto& c : f.children)
        if (!Holds(c, s)) return false;
      return true;
    case GFormula::Kind::kOr:
      for (const auto& c : f.children)
        if (Holds(c, s)) return true;
      return false;
  }
  return false;
}

bool Evaluator::Applicable(const GroundAction& a, const KState& s) {
  for (int atom : a.need_true)
    if (!KnownTrue(s, atom)) return false;
  for (int atom : a.need_false)
    if (!KnownFalse(s, atom)) return false;
  for (const auto& [ft, v] : a.need_value)
    if (s.values[static_cast<std::size_t>(ft)] != v) return false;
  return Holds(a.pre, s);
}

struct Evaluator::Pending {
  std::vector<std::pair<int, bool>> kf_add, kf_del;
  std::vector<std::pair<int, int>> assign;  // (fterm, value)
  std::vector<std::pair<int, int>> unassign;
  std::vector<std::pair<int, bool>> kw, kv;  // (id, add)
  std::vector<std::pair<std::vector<int>, bool>> kx;
  struct Uncertain {
    int atom;
    bool positive;
    std::vector<int> condition;  // literals
  };
  std::vector<Uncertain> uncertain;
};

void Evaluator::Collect(const std::vector<GEffect>& effects, const KState& s, Pending* p) {
  for (const auto& e : effects) {
    switch (e.kind) {
      case GEffect::Kind::kKf:
        (e.add ? p->kf_add : p->kf_del).push_back({e.index, e.positive});
        break;
      case GEffect::Kind::kKfDyn: {
        std::vector<int> args;
        bool ok = true;
        for (const auto& a : e.args) {
          const int v = Value(a, s);
          if (v == kUnknown || v >= model_->num_objects()) ok = false;
          args.push_back(v);
        }
        if (!ok) break;  // an effect on an unknown object changes no known fact
        const int atom = model_->AtomId(e.index, args);
        if (atom >= 0) (e.add ? p->kf_add : p->kf_del).push_back({atom, e.positive});
        break;
      }
      case GEffect::Kind::kAssign:
      case GEffect::Kind::kUnassign: {
        int ft = -1;
        const GTerm& lhs = e.args[0];
        if (lhs.kind == GTerm::Kind::kFTerm) {
          ft = lhs.index;
        } else if (lhs.kind == GTerm::Kind::kFunc) {
          std::vector<int> args;
          bool ok = true;
          for (const auto& a : lhs.args) {
            const int v = Value(a, s);
            if (v == kUnknown || v >= model_->num_objects()) ok = false;
            args.push_back(v);
          }
          if (ok) ft = model_->FTermId(lhs.index, args);
        }
        if (ft < 0) break;
        const int v = Value(e.args[1], s);
        if (e.kind == GEffect::Kind::kAssign) {
          if (v == kUnknown)
            p->unassign.push_back({ft, kUnknown});  // assigned an unknown value: forget it
          else
            p->assign.push_back({ft, v});
        } else {
          p->unassign.push_back({ft, v});
        }
        break;
      }
      case GEffect::Kind::kKw:
        p->kw.push_back({e.index, e.add});
        break;
      case GEffect::Kind::kKv: {
        const GTerm& t = e.args[0];
        int ft = t.kind == GTerm::Kind::kFTerm ? t.index : -1;
        if (t.kind == GTerm::Kind::kFunc) {
          std::vector<int> args;
          bool ok = true;
          for (const auto& a : t.args) {
            const int v = Value(a, s);
            if (v == kUnknown || v >= model_->num_objects()) ok = false;
            args.push_back(v);
          }
          if (ok) ft = model_->FTermId(t.index, args);
        }
        if (ft >= 0) p->kv.push_back({ft, e.add});
        break;
      }
      case GEffect::Kind::kKx:
        p->kx.push_back({e.oneof, e.add});
        break;
      case GEffect::Kind::kWhen:
        if (Holds(e.condition, s)) Collect(e.children, s, p);
        break;
      case GEffect::Kind::kWhenWorld: {
        bool all_known = true, some_false = false;
        for (int lit : e.condition_literals) {
          const int atom = lit / 2;
          const bool positive = (lit & 1) == 0;
          if (positive ? KnownTrue(s, atom) : KnownFalse(s, atom)) continue;
          all_known = false;
          if (positive ? KnownFalse(s, atom) : KnownTrue(s, atom)) some_false = true;
        }
        if (some_false) break;
        if (all_known) {
          Collect(e.children, s, p);
          break;
        }
        // Literals known true say nothing about which world it is: only the open ones are
        // the effect's condition.
        std::vector<int> open;
        for (int lit : e.condition_literals)
          if (!((lit & 1) == 0 ? KnownTrue(s, lit / 2) : KnownFalse(s, lit / 2))) open.push_back(lit);
        for (const auto& c : e.children)
          if (c.add) p->uncertain.push_back({c.index, c.positive, open});
        break;
      }
    }
  }
}

namespace {

// An exactly-one group G whose members an action moves: every world-conditional effect on
// an atom of G, or on a target L added together with deleting a member m, is conditioned
// on a single member m of G, so in the world of m exactly one atom f(m) holds afterwards.
// The group becomes exactly-one over {f(m)}, the other atoms are known false. Movements
// (logistics' loads, localize's moves of the robot through the cells) keep the oneof this
// way: without it the group would be dropped and a conformant plan never known to work.
struct KxMove {
  std::size_t group;              // index into the state's kx
  std::vector<int> atoms, image;  // G's open members and targets, and {f(m)}, both sorted
};

}  // namespace

void Evaluator::ApplyEffects(const std::vector<GEffect>& effects, const KState& s, KState* out) {
  Pending p;
  Collect(effects, s, &p);
  if (out != &s) *out = s;
  std::vector<KxMove> moves;
  if (!s.kx.empty() && !p.uncertain.empty()) {
    std::vector<int> definite;  // atoms an unconditional effect changes
    for (const auto& [a, pos] : p.kf_add) definite.push_back(a);
    for (const auto& [a, pos] : p.kf_del) definite.push_back(a);
    std::sort(definite.begin(), definite.end());
    std::vector<char> consumed(p.uncertain.size(), 0);
    for (std::size_t gi = 0; gi < s.kx.size(); ++gi) {
      std::vector<int> members;
      for (int a : s.kx[gi])
        if (!KnownTrue(s, a) && !KnownFalse(s, a)) members.push_back(a);
      const auto member_condition = [&](const Pending::Uncertain& u) {
        return u.condition.size() == 1 && (u.condition[0] & 1) == 0 &&
               std::binary_search(members.begin(), members.end(), u.condition[0] / 2);
      };
      // Targets: atoms added by an effect of m that also deletes m.
      KxMove mv{gi, members, {}};
      bool touched = false;
      for (const auto& u : p.uncertain) {
        if (std::binary_search(members.begin(), members.end(), u.atom)) touched = true;
        if (!u.positive || !member_condition(u)) continue;
        const int m = u.condition[0] / 2;
        for (const auto& d : p.uncertain)
          if (!d.positive && d.atom == m && d.condition == u.condition) mv.atoms.push_back(u.atom);
      }
      if (!touched) continue;
      std::sort(mv.atoms.begin(), mv.atoms.end());
      mv.atoms.erase(std::unique(mv.atoms.begin(), mv.atoms.end()), mv.atoms.end());
      const auto is_atom = [&](int a) { return std::binary_search(mv.atoms.begin(), mv.atoms.end(), a); };
      bool ok = true;
      for (int a : mv.atoms)
        if (std::binary_search(definite.begin(), definite.end(), a) ||
            (!std::binary_search(members.begin(), members.end(), a) && !KnownFalse(s, a)))
          ok = false;
      for (const auto& u : p.uncertain)
        if (is_atom(u.atom) && !member_condition(u)) ok = false;
      // The world of each member m: m holds, its deletions then its additions apply.
      for (std::size_t k = 0; k < members.size() && ok; ++k) {
        const int m = members[k];
        bool m_holds = true;
        std::vector<int> added;
        for (const auto& u : p.uncertain) {
          if (!is_atom(u.atom) || u.condition[0] != m * 2) continue;
          if (u.positive)
            added.push_back(u.atom);
          else if (u.atom == m && std::find(added.begin(), added.end(), m) == added.end())
            m_holds = false;
        }
        if (m_holds) added.push_back(m);
        std::sort(added.begin(), added.end());
        added.erase(std::unique(added.begin(), added.end()), added.end());
        if (added.size() != 1) ok = false;
        else mv.image.push_back(added[0]);
      }
      if (!ok) continue;
      std::sort(mv.image.begin(), mv.image.end());
      mv.image.erase(std::unique(mv.image.begin(), mv.image.end()), mv.image.end());
      for (std::size_t i = 0; i < p.uncertain.size(); ++i)
        if (is_atom(p.uncertain[i].atom)) consumed[i] = 1;
      moves.push_back(std::move(mv));
    }
    if (!moves.empty()) {
      // The moved groups are taken out here and rewritten below; the clauses about the old
      // values of their atoms are dropped with the other constraints on changed atoms.
      std::vector<char> moved(s.kx.size(), 0);
      for (const auto& mv : moves) moved[mv.group] = 1;
      std::vector<std::vector<int>> kept;
      for (std::size_t g = 0; g < s.kx.size(); ++g)
        if (moved[g] == 0) kept.push_back(s.kx[g]);
      out->kx = std::move(kept);
      std::vector<Pending::Uncertain> rest;
      for (std::size_t i = 0; i < p.uncertain.size(); ++i)
        if (consumed[i] == 0) rest.push_back(std::move(p.uncertain[i]));
      p.uncertain = std::move(rest);
      // An atom is false after the action if one group's moves leave it out, else unknown.
      std::vector<int> excluded, possible;
      for (const auto& mv : moves)
        for (int a : mv.atoms)
          (std::binary_search(mv.image.begin(), mv.image.end(), a) ? possible : excluded).push_back(a);
      std::sort(excluded.begin(), excluded.end());
      std::sort(possible.begin(), possible.end());
      possible.erase(std::unique(possible.begin(), possible.end()), possible.end());
      excluded.erase(std::unique(excluded.begin(), excluded.end()), excluded.end());
      for (int a : excluded) p.kf_add.push_back({a, false});
      for (int a : possible)
        if (!std::binary_search(excluded.begin(), excluded.end(), a)) {
          p.kf_del.push_back({a, true});
          p.kf_del.push_back({a, false});
        }
    }
  }
  // Constraints (Kx groups, clauses) over atoms an effect changes no longer hold: drop them,
  // except clauses that an uncertain conditional effect provably keeps true (KeepsClause).
  {
    std::vector<int> changed;
    for (const auto& [atom, pos] : p.kf_del) changed.push_back(atom);
    for (const auto& [atom, pos] : p.kf_add) changed.push_back(atom);
    for (const auto& u : p.uncertain) changed.push_back(u.atom);
    if (!changed.empty() && (!out->kx.empty() || !out->clauses.empty())) {
      std::sort(changed.begin(), changed.end());
      const auto is_changed = [&](int atom) { return std::binary_search(changed.begin(), changed.end(), atom); };
      const auto touches_atoms = [&](const std::vector<int>& g, bool literals) {
        for (int x : g)
          if (is_changed(literals ? x / 2 : x)) return true;
        return false;
      };
      out->kx.erase(std::remove_if(out->kx.begin(), out->kx.end(),
                                   [&](const std::vector<int>& g) { return touches_atoms(g, false); }),
                    out->kx.end());
      // An uncertain effect "cond -> L" on an atom that was unknown makes L' = L | cond.
      // A clause stays true if each changed literal in it is such an L (it only grows), or
      // if exactly one is the opposite ~L and the clause also holds one of that effect's
      // condition literals over an unchanged atom (when cond made L true, that literal is
      // true). Anything else is dropped (sound: knowledge is only lost).
      const auto uncertain_of = [&](int atom) -> const Pending::Uncertain* {
        const Pending::Uncertain* found = nullptr;
        for (const auto& u : p.uncertain) {
          if (u.atom != atom) continue;
          if (found) return nullptr;  // two effects on one atom: not analysed
          found = &u;
        }
        return found;
      };
      const auto keeps_clause = [&](const std::vector<int>& clause) {
        int opposite = 0;
        for (int lit : clause) {
          const int atom = lit / 2;
          if (!is_changed(atom)) continue;
          for (const auto& [a, pos] : p.kf_del)
            if (a == atom) return false;
          for (const auto& [a, pos] : p.kf_add)
            if (a == atom) return false;
          const Pending::Uncertain* u = uncertain_of(atom);
          if (!u) return false;
          if (lit == atom * 2 + (u->positive ? 0 : 1)) continue;  // L: only grows
          bool covered = false;
          for (int c : u->condition)
            covered = covered ||
                      (!is_changed(c / 2) && std::find(clause.begin(), clause.end(), c) != clause.end());
          if (!covered || ++opposite > 1) return false;
        }
        return true;
      };
      out->clauses.erase(std::remove_if(out->clauses.begin(), out->clauses.end(),
                                        [&](const std::vector<int>& g) {
                                          return touches_atoms(g, true) && !keeps_clause(g);
                                        }),
                         out->clauses.end());
    }
  }
  // Deletions first, then additions (STRIPS order), all conditions read in `s`.
  for (const auto& [atom, pos] : p.kf_del) Forget(out, atom, pos);
  for (const auto& [ft, v] : p.unassign) {
    auto& slot = out->values[static_cast<std::size_t>(ft)];
    if (v == kUnknown || slot == v) slot = kUnknown;
  }
  for (const auto& [id, add] : p.kw)
    if (!add) SetKw(out, id, false);
  for (const auto& [id, add] : p.kv)
    if (!add) SetKv(out, id, false);
  for (const auto& [group, add] : p.kx) {
    if (add) continue;
    std::vector<int> g = group;
    std::sort(g.begin(), g.end());
    out->kx.erase(std::remove(out->kx.begin(), out->kx.end(), g), out->kx.end());
  }
  for (const auto& [atom, pos] : p.kf_add) SetKnown(out, atom, pos);
  // World-conditional effects with an unknown condition: the literal becomes unknown, but
  // "condition -> literal" holds for an addition (additions apply last), and for a deletion
  // when no addition of the atom can fire in the same world (their conditions exclusive:
  // complementary literals, or two members of one exactly-one group). An atom known before
  // keeps its value unless an effect of the other sign fires: "old literal | their
  // conditions", when each is one literal. All of these speak of the conditions before the
  // action: when the action also changes a condition atom they are not recorded (except
  // "when m: !m", which leaves m false).
  std::vector<int> changed_atoms;
  if (!p.uncertain.empty()) {
    for (const auto& [atom, pos] : p.kf_del) changed_atoms.push_back(atom);
    for (const auto& [atom, pos] : p.kf_add) changed_atoms.push_back(atom);
    for (const auto& u : p.uncertain) changed_atoms.push_back(u.atom);
    std::sort(changed_atoms.begin(), changed_atoms.end());
  }
  const auto is_changed = [&](int atom) {
    return std::binary_search(changed_atoms.begin(), changed_atoms.end(), atom);
  };
  std::unordered_map<int, std::vector<std::size_t>> groups_of;  // atom -> groups of s
  const auto exclusive = [&](const std::vector<int>& c1, const std::vector<int>& c2) {
    if (groups_of.empty())
      for (std::size_t g = 0; g < s.kx.size(); ++g)
        for (int x : s.kx[g]) groups_of[x].push_back(g);
    for (int l1 : c1)
      for (int l2 : c2) {
        if (l1 == (l2 ^ 1)) return true;
        if ((l1 & 1) || (l2 & 1) || l1 == l2) continue;
        const auto i1 = groups_of.find(l1 / 2), i2 = groups_of.find(l2 / 2);
        if (i1 == groups_of.end() || i2 == groups_of.end()) continue;
        for (std::size_t g : i1->second)
          if (std::find(i2->second.begin(), i2->second.end(), g) != i2->second.end()) return true;
      }
    return false;
  };
  std::stable_sort(p.uncertain.begin(), p.uncertain.end(),
                   [](const Pending::Uncertain& x, const Pending::Uncertain& y) { return x.atom < y.atom; });
  for (std::size_t i = 0; i < p.uncertain.size();) {
    std::size_t j = i;
    while (j < p.uncertain.size() && p.uncertain[j].atom == p.uncertain[i].atom) ++j;
    const int atom = p.uncertain[i].atom;
    const auto [first, last] = std::equal_range(changed_atoms.begin(), changed_atoms.end(), atom);
    const bool only_these = last - first == static_cast<long>(j - i);
    bool forgotten = false;
    for (std::size_t k = i; k < j; ++k) {
      const auto& u = p.uncertain[k];
      const bool was = u.positive ? KnownTrue(s, atom) : KnownFalse(s, atom);
      if (was) continue;
      if (!u.positive && u.condition.size() == 1 && u.condition[0] == atom * 2 && last - first == 1) {
        SetKnown(out, atom, false);
        continue;
      }
      Forget(out, atom, true);
      Forget(out, atom, false);
      forgotten = true;
      bool condition_changed = false;
      for (int c : u.condition) condition_changed = condition_changed || is_changed(c / 2);
      if (condition_changed) continue;
      bool sound = true;
      for (std::size_t o = i; o < j && sound && !u.positive; ++o)
        if (p.uncertain[o].positive && !exclusive(u.condition, p.uncertain[o].condition)) sound = false;
      if (!sound) continue;
      std::vector<int> clause{atom * 2 + (u.positive ? 0 : 1)};
      for (int c : u.condition) clause.push_back(c ^ 1);
      std::sort(clause.begin(), clause.end());
      out->clauses.push_back(std::move(clause));
    }
    const bool known_true = KnownTrue(s, atom), known_false = KnownFalse(s, atom);
    if (forgotten && only_these && (known_true || known_false)) {
      std::vector<int> frame{atom * 2 + (known_true ? 0 : 1)};
      for (std::size_t k = i; k < j && !frame.empty(); ++k) {
        const auto& u = p.uncertain[k];
        if (u.positive == known_true) continue;  // keeps the old value
        if (u.condition.size() != 1 || is_changed(u.condition[0] / 2))
          frame.clear();
        else
          frame.push_back(u.condition[0]);
      }
      if (frame.size() >= 2) {
        std::sort(frame.begin(), frame.end());
        frame.erase(std::unique(frame.begin(), frame.end()), frame.end());
        out->clauses.push_back(std::move(frame));
      }
    }
    i = j;
  }
  for (const auto& [ft, v] : p.assign) out->values[static_cast<std::size_t>(ft)] = v;
  for (const auto& [id, add] : p.kw)
    if (add) SetKw(out, id, true);
  for (const auto& [id, add] : p.kv)
    if (add) SetKv(out, id, true);
  for (const auto& [group, add] : p.kx) {
    if (!add) continue;
    std::vector<int> g = group;
    std::sort(g.begin(), g.end());
    g.erase(std::unique(g.begin(), g.end()), g.end());
    out->kx.push_back(std::move(g));
  }
  for (auto& mv : moves) out->kx.push_back(std::move(mv.image));
  Normalise(out);
}

KState Evaluator::Apply(const GroundAction& a, const KState& s) {
  KState out;
  ApplyEffects(a.effects, s, &out);
  return out;
}

bool Evaluator::MergeCases(KState* s) const {
  // Reasoning by cases over an exactly-one group: if every member m that may hold implies
  // the literal L (a binary clause L | !m), then L holds. This is what makes a conformant
  // plan known to work (dunk every package: each "in(p) -> defused" case is covered). Only
  // binary clauses are used, so the test stays linear in the clauses.
  std::unordered_map<int, std::vector<int>> groups_of;  // atom -> Kx groups holding it
  const auto build_groups_of = [&] {
    if (!groups_of.empty()) return;
    for (std::size_t g = 0; g < s->kx.size(); ++g)
      for (int a : s->kx[g]) groups_of[a].push_back(static_cast<int>(g));
  };
  bool changed = false;
  // A clause of positive literals over members of one group: exactly one member holds, so
  // it is one of the clause's; the others are false.
  for (const auto& c : s->clauses) {
    if (std::any_of(c.begin(), c.end(), [](int lit) { return (lit & 1) != 0; })) continue;
    build_groups_of();
    const auto it = groups_of.find(c[0] / 2);
    if (it == groups_of.end()) continue;
    for (int g : it->second) {
      const auto& members = s->kx[static_cast<std::size_t>(g)];
      const bool within = std::all_of(c.begin(), c.end(), [&](int lit) {
        return (lit & 1) == 0 && std::binary_search(members.begin(), members.end(), lit / 2);
      });
      if (!within) continue;
      for (int a : members)
        if (!KnownFalse(*s, a) && !std::binary_search(c.begin(), c.end(), a * 2)) {
          SetKnown(s, a, false);
          changed = true;
        }
    }
  }
  if (changed) return true;
  std::vector<std::pair<int, int>> implied;  // (literal L, atom m) for the clause L | !m
  for (const auto& c : s->clauses) {
    if (c.size() != 2) continue;
    if (c[1] & 1) implied.push_back({c[0], c[1] / 2});
    if (c[0] & 1) implied.push_back({c[1], c[0] / 2});
  }
  if (implied.empty()) return false;
  std::sort(implied.begin(), implied.end());
  build_groups_of();
  for (std::size_t i = 0; i < implied.size();) {
    std::size_t j = i;
    while (j < implied.size() && implied[j].first == implied[i].first) ++j;
    const int lit = implied[i].first;
    const bool lit_known = (lit & 1) ? KnownFalse(*s, lit / 2) : KnownTrue(*s, lit / 2);
    if (!lit_known) {
      const auto covers = [&](int a) {
        if (KnownFalse(*s, a)) return true;
        return std::binary_search(implied.begin() + static_cast<long>(i), implied.begin() + static_cast<long>(j),
                                  std::make_pair(lit, a));
      };
      bool learnt = false;
      for (std::size_t k = i; k < j && !learnt; ++k) {
        auto it = groups_of.find(implied[k].second);
        if (it == groups_of.end()) continue;
        for (int g : it->second) {
          const auto& members = s->kx[static_cast<std::size_t>(g)];
          if (std::all_of(members.begin(), members.end(), covers)) {
            SetKnown(s, lit / 2, (lit & 1) == 0);
            learnt = changed = true;
            break;
          }
        }
      }
    }
    i = j;
  }
  return changed;
}

void Evaluator::Normalise(KState* s) const {
  // Kx inference (one member known true -> the others known false; all but one known
  // false -> the last known true) and unit propagation over clauses, to a fixpoint.
  // Resolved groups and satisfied clauses are dropped, so equal knowledge is equal state.
  const auto lit_true = [&](int lit) {
    return (lit & 1) ? KnownFalse(*s, lit / 2) : KnownTrue(*s, lit / 2);
  };
  const auto lit_false = [&](int lit) {
    return (lit & 1) ? KnownTrue(*s, lit / 2) : KnownFalse(*s, lit / 2);
  };
  bool changed = true;
  while (changed && (!s->kx.empty() || !s->clauses.empty())) {
    changed = false;
    for (std::size_t i = 0; i < s->kx.size();) {
      const auto& g = s->kx[i];
      int n_true = 0, n_false = 0, open = -1;
      for (int a : g) {
        if (KnownTrue(*s, a))
          ++n_true;
        else if (KnownFalse(*s, a))
          ++n_false;
        else
          open = a;
      }
      const int n = static_cast<int>(g.size());
      bool resolved = false;
      if (n_true > 1 || n_false == n) {
        s->inconsistent = true;
        resolved = true;
      } else if (n_true == 1) {
        for (int a : g)
          if (!KnownTrue(*s, a)) SetKnown(s, a, false);
        resolved = true;
      } else if (n_false == n - 1) {
        SetKnown(s, open, true);
        resolved = true;
      }
      if (resolved) {
        s->kx.erase(s->kx.begin() + static_cast<long>(i));
        changed = true;
      } else {
        ++i;
      }
    }
    for (std::size_t i = 0; i < s->clauses.size();) {
      auto& c = s->clauses[i];
      bool satisfied = false;
      std::vector<int> open;
      for (int lit : c) {
        if (lit_true(lit)) {
          satisfied = true;
          break;
        }
        if (!lit_false(lit)) open.push_back(lit);
      }
      if (satisfied || open.size() <= 1) {
        if (!satisfied && open.empty()) s->inconsistent = true;
        if (!satisfied && open.size() == 1) SetKnown(s, open[0] / 2, (open[0] & 1) == 0);
        s->clauses.erase(s->clauses.begin() + static_cast<long>(i));
        changed = true;
        continue;
      }
      if (open.size() != c.size()) {
        c = std::move(open);
        changed = true;
      }
      ++i;
    }
    if (!changed && !s->kx.empty() && !s->clauses.empty()) changed = MergeCases(s);
  }
  // Kw(φ) with φ known in Kf, and Kv(t) with t's value known, add nothing: clear them, so
  // that re-sensing known facts gives the same state, and a fact that later becomes unknown
  // again (an effect deletes it, an uncertain conditional effect) needs a new sensing
  // action before it can be branched on.
  const std::size_t w = model_->words();
  for (std::size_t i = 0; i < w; ++i) s->bits[2 * w + i] &= ~(s->bits[i] | s->bits[w + i]);
  for (std::size_t ft = 0; ft < s->values.size(); ++ft)
    if (s->values[ft] != kUnknown) SetBit(s, 3, static_cast<int>(ft), false);
  std::sort(s->kx.begin(), s->kx.end());
  s->kx.erase(std::unique(s->kx.begin(), s->kx.end()), s->kx.end());
  std::sort(s->clauses.begin(), s->clauses.end());
  s->clauses.erase(std::unique(s->clauses.begin(), s->clauses.end()), s->clauses.end());
}

}  // namespace kaboum::planner::internal
