// Model: dense numbering of ground atoms and function terms, static predicates and
// functions, the externs a task uses, and the initial knowledge.

#include <algorithm>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner::internal {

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
      if (e.atom.kind == Atom::Kind::kPredicate)
        (*preds)[static_cast<std::size_t>(e.atom.index)] = 1;
      if (e.atom.kind == Atom::Kind::kEquals && e.atom.args[0].kind == Term::Kind::kFunction)
        (*funcs)[static_cast<std::size_t>(e.atom.args[0].index)] = 1;
      break;
    case Database::kKv:
      if (e.term.kind == Term::Kind::kFunction)
        (*funcs)[static_cast<std::size_t>(e.term.index)] = 1;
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

}  // namespace

Model::Model(const Task& task) : task_(&task) {
  const Domain& d = domain();
  const int n_obj = num_objects();
  type_objects_.assign(d.types.size(), {});
  position_in_type_.assign(d.types.size(), std::vector<int>(static_cast<std::size_t>(n_obj), -1));
  for (int o = 0; o < n_obj; ++o)
    for (std::size_t t = 0; t < d.types.size(); ++t)
      if (d.IsSubtype(task.object(static_cast<std::size_t>(o)).type, static_cast<int>(t))) {
        position_in_type_[t][static_cast<std::size_t>(o)] =
            static_cast<int>(type_objects_[t].size());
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
  const int id =
      GroundIndex(domain().predicates[static_cast<std::size_t>(pred)].parameter_types, args);
  return id < 0 ? -1 : pred_offset_[static_cast<std::size_t>(pred)] + id;
}

int Model::FTermId(int func, const std::vector<int>& args) const {
  const int id =
      GroundIndex(domain().functions[static_cast<std::size_t>(func)].parameter_types, args);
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

}  // namespace kaboum::planner::internal
