#pragma once
// Ground model of a Task: atoms and function terms numbered densely, actions grounded
// with static facts folded, and the knowledge state (Kf true/false bits, function values,
// Kw bits, Kv bits, unresolved Kx groups) with its queries and updates (not installed).

#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "kaboum/planner/externs.h"
#include "kaboum/planner/language.h"

namespace kaboum::planner::internal {

constexpr int kUnknown = -1;

/// A ground (variable-free) term.
struct GTerm {
  enum class Kind { kConst, kFTerm, kFunc, kExtern };
  Kind kind = Kind::kConst;
  int index = -1;  // value id, fterm id, function index, extern index
  bool cached = false;
  std::vector<GTerm> args;
};

/// A ground query formula.
struct GFormula {
  enum class Kind { kTrue, kFalse, kLit, kLitDyn, kKw, kKwDyn, kKv, kEq, kExtern, kNot, kAnd, kOr };
  Kind kind = Kind::kTrue;
  bool positive = true;
  int index = -1;          // atom id (kLit, kKw), predicate (kLitDyn/kKwDyn), extern (kExtern)
  bool cached = false;
  std::vector<GTerm> args;  // kLitDyn/kKwDyn/kExtern arguments, kEq {lhs, rhs}, kKv {term}
  std::vector<GFormula> children;
};

/// A ground effect.
struct GEffect {
  enum class Kind { kKf, kKfDyn, kAssign, kUnassign, kKw, kKv, kKx, kWhen, kWhenWorld };
  Kind kind = Kind::kKf;
  bool add = true;
  bool positive = true;
  int index = -1;            // atom id (kKf, kKw) or predicate (kKfDyn)
  std::vector<GTerm> args;   // kKfDyn args; kAssign/kUnassign {function term, value}; kKv {term}
  std::vector<int> oneof;    // kKx atoms
  GFormula condition;        // kWhen
  std::vector<int> condition_literals;  // kWhenWorld: literals (atom * 2 + negated)
  std::vector<GEffect> children;
};

struct GroundAction {
  int schema = -1;
  std::vector<int> args;  // object ids
  GFormula pre;
  std::vector<GEffect> effects;
  // Necessary conditions from the top-level conjunction, for a fast applicability filter
  // and for the relaxation.
  std::vector<int> need_true, need_false;
  std::vector<std::pair<int, int>> need_value;  // (fterm, value)
};

/// Knowledge state. Canonical: equal knowledge gives equal objects (Kx groups sorted and
/// dropped once resolved), so it can be hashed for duplicate detection.
struct KState {
  std::vector<std::uint64_t> bits;  // [Kf true | Kf false | Kw] over atoms, then Kv over fterms
  std::vector<std::int32_t> values;  // per fterm, kUnknown or a value id
  std::vector<std::vector<int>> kx;  // unresolved exactly-one groups, each sorted
  // Unresolved clauses (disjunctions of literals atom * 2 + negated), each sorted.
  std::vector<std::vector<int>> clauses;
  bool inconsistent = false;
  bool operator==(const KState& o) const {
    return bits == o.bits && values == o.values && kx == o.kx && clauses == o.clauses &&
           inconsistent == o.inconsistent;
  }
  std::size_t Hash() const;
  std::size_t bytes() const {
    std::size_t b = sizeof(KState) + bits.size() * 8 + values.size() * 4;
    for (const auto& g : kx) b += sizeof(g) + g.size() * 4;
    for (const auto& g : clauses) b += sizeof(g) + g.size() * 4;
    return b;
  }
};

struct KStateHash {
  std::size_t operator()(const KState& s) const { return s.Hash(); }
};

/// Immutable ground model of a task.
class Model {
 public:
  explicit Model(const Task& task);

  const Task& task() const { return *task_; }
  const Domain& domain() const { return *task_->domain; }
  int num_atoms() const { return num_atoms_; }
  int num_fterms() const { return num_fterms_; }
  int num_objects() const { return static_cast<int>(task_->num_objects()); }
  const std::vector<GroundAction>& actions() const { return actions_; }
  const GFormula& goal() const { return goal_; }
  const KState& initial_state() const { return init_; }
  const std::vector<int>& objects_of_type(int type) const { return type_objects_[static_cast<std::size_t>(type)]; }
  /// The value type of the function of an fterm.
  int fterm_value_type(int fterm) const;
  /// Atom id of pred(args) (object ids), or -1 if an argument has the wrong type.
  int AtomId(int pred, const std::vector<int>& args) const;
  int FTermId(int func, const std::vector<int>& args) const;
  /// Mixed-radix index of `args` over the objects of each parameter type; -1 if ill-typed.
  int GroundIndex(const std::vector<int>& types, const std::vector<int>& args) const;
  void DecodeAtom(int atom, int* pred, std::vector<int>* args) const;
  void DecodeFTerm(int fterm, int* func, std::vector<int>* args) const;
  std::string AtomName(int atom) const;
  std::string FTermName(int fterm) const;
  std::string ActionName(const GroundAction& a) const;
  bool IsStaticPredicate(int pred) const { return static_pred_[static_cast<std::size_t>(pred)]; }
  /// Externs referenced by the domain's actions and the goal.
  const std::vector<int>& used_externs() const { return used_externs_; }
  /// Atoms whose truth can be sensed (Kw effects), for validation worlds.
  const std::vector<int>& sensed_atoms() const { return sensed_atoms_; }
  const std::vector<int>& sensed_fterms() const { return sensed_fterms_; }
  std::size_t words() const { return words_; }

  // Grounds a formula / effect of a scope with variable bindings (object ids).
  GFormula GroundFormula(const Formula& f, std::vector<int>& binding) const;
  void GroundEffect(const Effect& e, std::vector<int>& binding, std::vector<GEffect>* out) const;

 private:
  GTerm GroundTerm(const Term& t, const std::vector<int>& binding) const;
  void ComputeStatics();
  void GroundActions();
  void CollectExterns();

  const Task* task_;
  std::vector<std::vector<int>> type_objects_;
  std::vector<std::vector<int>> position_in_type_;  // [type][object] -> position or -1
  std::vector<int> pred_offset_, func_offset_;
  int num_atoms_ = 0, num_fterms_ = 0;
  std::size_t words_ = 0;
  std::vector<char> static_pred_, static_func_;
  std::vector<GroundAction> actions_;
  GFormula goal_;
  KState init_;
  std::vector<int> used_externs_, sensed_atoms_, sensed_fterms_;
};

/// Per-search evaluation context: extern calls (with per-call statistics), interned
/// non-object values (extern results), queries and effects.
class Evaluator {
 public:
  Evaluator(const Model& model, const ExternRegistry& externs);

  const Model& model() const { return *model_; }
  KState EmptyState() const;

  bool KnownTrue(const KState& s, int atom) const { return Bit(s, 0, atom); }
  bool KnownFalse(const KState& s, int atom) const { return Bit(s, 1, atom); }
  bool InKw(const KState& s, int atom) const { return Bit(s, 2, atom); }
  bool InKv(const KState& s, int fterm) const;
  void SetKnown(KState* s, int atom, bool value) const;
  void Forget(KState* s, int atom, bool value) const;
  void SetKw(KState* s, int atom, bool on) const;
  void SetKv(KState* s, int fterm, bool on) const;

  /// Evaluates a query; unknown terms make K(...) false.
  bool Holds(const GFormula& f, const KState& s);
  /// Value id of a term or kUnknown.
  int Value(const GTerm& t, const KState& s);
  /// Applies an action's effects (conditions evaluated in `s`) and Kx propagation.
  KState Apply(const GroundAction& a, const KState& s);
  void ApplyEffects(const std::vector<GEffect>& effects, const KState& s, KState* out);
  /// Kx propagation and canonical form.
  void Normalise(KState* s) const;
  /// One round of reasoning by cases over Kx groups (binary clauses, and positive clauses
  /// within one group); true if it learnt.
  bool MergeCases(KState* s) const;
  bool Applicable(const GroundAction& a, const KState& s);

  /// Name of a value id (object name or interned symbol / number).
  const std::string& ValueName(int value) const;
  int InternValue(const std::string& name);
  const std::map<std::string, ExternStats>& extern_stats() const { return stats_; }

 private:
  bool Bit(const KState& s, int block, int i) const {
    const std::size_t k = static_cast<std::size_t>(block) * model_->words() * 64 + static_cast<std::size_t>(i);
    return (s.bits[k >> 6] >> (k & 63)) & 1;
  }
  void SetBit(KState* s, int block, int i, bool on) const {
    const std::size_t k = static_cast<std::size_t>(block) * model_->words() * 64 + static_cast<std::size_t>(i);
    if (on)
      s->bits[k >> 6] |= std::uint64_t{1} << (k & 63);
    else
      s->bits[k >> 6] &= ~(std::uint64_t{1} << (k & 63));
  }
  int CallExtern(int ext, bool cached, const std::vector<GTerm>& args, const KState& s, bool* ok);

  struct Pending;
  void Collect(const std::vector<GEffect>& effects, const KState& s, Pending* p);

  const Model* model_;
  const ExternRegistry* externs_;
  std::vector<std::string> extra_values_;
  std::unordered_map<std::string, int> value_ids_;
  std::map<std::string, ExternStats> stats_;
  std::vector<std::string> arg_names_;
};

}  // namespace kaboum::planner::internal
