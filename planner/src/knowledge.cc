// Knowledge layout and reasoning: the state's bit blocks, its hash, Kx propagation,
// reasoning by cases and the canonical form.

#include <algorithm>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner::internal {

std::size_t KState::Hash() const {
  std::uint64_t h = 0x9e3779b97f4a7c15ULL;
  const auto mix = [&h](std::uint64_t v) { h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2); };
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
void Evaluator::Forget(KState* s, int atom, bool value) const {
  SetBit(s, value ? 0 : 1, atom, false);
}
void Evaluator::SetKw(KState* s, int atom, bool on) const { SetBit(s, 2, atom, on); }
void Evaluator::SetKv(KState* s, int fterm, bool on) const { SetBit(s, 3, fterm, on); }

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
        return std::binary_search(implied.begin() + static_cast<long>(i),
                                  implied.begin() + static_cast<long>(j), std::make_pair(lit, a));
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
