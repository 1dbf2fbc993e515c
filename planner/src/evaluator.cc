// Evaluator: interned values, extern calls and the evaluation of ground terms and queries
// in a knowledge state.

#include <algorithm>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner::internal {

Evaluator::Evaluator(const Model& model, const ExternRegistry& externs)
    : model_(&model), externs_(&externs) {}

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
      throw InvalidArgument("extern '" + decl.name +
                            "' is declared ': bool' but returned the term '" + result.AsTermName() +
                            "'");
    return result.truth ? 1 : 0;
  }
  if (result.kind == ExternValue::Kind::kTruth)
    throw InvalidArgument("extern '" + decl.name +
                          "' should return a term but returned a truth value");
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

}  // namespace kaboum::planner::internal
