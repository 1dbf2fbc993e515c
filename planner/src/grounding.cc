// Grounding: terms, formulas, effects and actions of the task instantiated over its objects,
// with static facts folded into constants.

#include <algorithm>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner::internal {

namespace {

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

void Model::GroundEffect(const Effect& e, std::vector<int>& binding,
                         std::vector<GEffect>* out) const {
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
        throw InvalidArgument(
            "unsupported construct: a PDDL when-condition must be a conjunction of literals");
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
        throw InvalidArgument(
            "unsupported construct: a PDDL when-effect must add or delete literals");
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
        throw InvalidArgument(
            "unsupported construct: Kw effect whose arguments are function terms");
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
          if (f.kind == GFormula::Kind::kLit)
            (f.positive ? g.need_true : g.need_false).push_back(f.index);
          if (f.kind == GFormula::Kind::kEq && f.positive &&
              f.args[0].kind == GTerm::Kind::kFTerm && f.args[1].kind == GTerm::Kind::kConst)
            g.need_value.push_back({f.args[0].index, f.args[1].index});
          if (f.kind == GFormula::Kind::kEq && f.positive &&
              f.args[1].kind == GTerm::Kind::kFTerm && f.args[0].kind == GTerm::Kind::kConst)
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
  sensed_fterms_.erase(std::unique(sensed_fterms_.begin(), sensed_fterms_.end()),
                       sensed_fterms_.end());
}

}  // namespace kaboum::planner::internal
