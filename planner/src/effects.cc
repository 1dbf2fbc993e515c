// Effects: an action's effects collected in a knowledge state and applied, with the
// exactly-one groups an action moves carried over.

#include <algorithm>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner::internal {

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
          if (!((lit & 1) == 0 ? KnownTrue(s, lit / 2) : KnownFalse(s, lit / 2)))
            open.push_back(lit);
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
      const auto is_atom = [&](int a) {
        return std::binary_search(mv.atoms.begin(), mv.atoms.end(), a);
      };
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
        if (added.size() != 1)
          ok = false;
        else
          mv.image.push_back(added[0]);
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
          (std::binary_search(mv.image.begin(), mv.image.end(), a) ? possible : excluded)
              .push_back(a);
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
      const auto is_changed = [&](int atom) {
        return std::binary_search(changed.begin(), changed.end(), atom);
      };
      const auto touches_atoms = [&](const std::vector<int>& g, bool literals) {
        for (int x : g)
          if (is_changed(literals ? x / 2 : x)) return true;
        return false;
      };
      out->kx.erase(
          std::remove_if(out->kx.begin(), out->kx.end(),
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
            covered = covered || (!is_changed(c / 2) &&
                                  std::find(clause.begin(), clause.end(), c) != clause.end());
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
  std::stable_sort(
      p.uncertain.begin(), p.uncertain.end(),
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
      if (!u.positive && u.condition.size() == 1 && u.condition[0] == atom * 2 &&
          last - first == 1) {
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
        if (p.uncertain[o].positive && !exclusive(u.condition, p.uncertain[o].condition))
          sound = false;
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

}  // namespace kaboum::planner::internal
