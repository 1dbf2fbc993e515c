#include <algorithm>
#include <functional>
#include <queue>
#include <unordered_map>

#include "heuristic_internal.h"

namespace kaboum::planner::internal {

int RelaxedHeuristic::PairFact(int fterm, int value) {
  auto [it, fresh] = pair_index_.emplace(std::make_pair(fterm, value), 0);
  if (fresh) {
    it->second = num_facts_++;
    if (pairs_of_fterm_.size() <= static_cast<std::size_t>(fterm))
      pairs_of_fterm_.resize(static_cast<std::size_t>(fterm) + 1);
    pairs_of_fterm_[static_cast<std::size_t>(fterm)].push_back(it->second);
  }
  return it->second;
}

void RelaxedHeuristic::AddEffects(const std::vector<GEffect>& effects, RAction* a) {
  for (const auto& e : effects) {
    switch (e.kind) {
      case GEffect::Kind::kKf:
        if (e.add) {
          a->add.push_back(Fact(e.index, e.positive));
          a->del.push_back(Fact(e.index, !e.positive));
        } else {
          a->del.push_back(Fact(e.index, e.positive));
        }
        break;
      case GEffect::Kind::kKfDyn:
        if (e.add) sound_ = false;  // adds we cannot see: no dead-end pruning
        break;
      case GEffect::Kind::kAssign:
        if (e.args[0].kind == GTerm::Kind::kFTerm && e.args[1].kind == GTerm::Kind::kConst) {
          a->add.push_back(PairFact(e.args[0].index, e.args[1].index));
        } else {
          sound_ = false;
        }
        break;
      case GEffect::Kind::kUnassign:
        if (e.args[0].kind == GTerm::Kind::kFTerm && e.args[1].kind == GTerm::Kind::kConst)
          a->del.push_back(PairFact(e.args[0].index, e.args[1].index));
        break;
      case GEffect::Kind::kKw:
        if (e.add) a->sense.push_back(e.index);
        break;
      case GEffect::Kind::kKv:
        if (e.add && e.args[0].kind == GTerm::Kind::kFTerm) {
          const int ft = e.args[0].index;
          for (int v : model_->objects_of_type(model_->fterm_value_type(ft)))
            a->add.push_back(PairFact(ft, v));
        } else if (e.add) {
          sound_ = false;
        }
        break;
      case GEffect::Kind::kKx:
        break;
      case GEffect::Kind::kWhen:
        AddEffects(e.children, a);
        break;
      case GEffect::Kind::kWhenWorld:
        // Its uncertain case creates clauses the relaxation cannot foresee.
        sound_ = false;
        if (worlds_)
          a->conditional.push_back(&e);  // a relaxed action of its own, with its condition
        else
          AddEffects(e.children, a);
        break;
    }
  }
}

int RelaxedHeuristic::WorldFact(int atom, bool positive) {
  int& w = world_fact_[static_cast<std::size_t>(Fact(atom, positive))];
  if (w < 0) {
    w = num_facts_++;
    world_known_.push_back(Fact(atom, positive));
    world_atom_.push_back(atom * 2 + (positive ? 0 : 1));
  }
  return w;
}

RelaxedHeuristic::~RelaxedHeuristic() {
  if (memory_) *memory_ -= cache_bytes_;
}

RelaxedHeuristic::RelaxedHeuristic(Evaluator& eval, bool worlds, std::uint64_t* memory)
    : eval_(&eval), model_(&eval.model()), worlds_(worlds), memory_(memory) {
  num_atoms_ = model_->num_atoms();
  num_facts_ = 2 * num_atoms_;
  world_fact_.assign(static_cast<std::size_t>(num_facts_), -1);
  std::vector<RAction> conditional_actions;
  for (const auto& g : model_->actions()) {
    RAction a;
    for (int atom : g.need_true) a.pre.push_back(Fact(atom, true));
    for (int atom : g.need_false) a.pre.push_back(Fact(atom, false));
    for (const auto& [ft, v] : g.need_value) a.pre.push_back(PairFact(ft, v));
    // Memoised extern conjuncts: never true -> the action never applies; true for one
    // assignment of its function terms -> those values are preconditions.
    bool disabled = false;
    const auto fold_extern = [&](const GFormula& f) {
      if (f.kind != GFormula::Kind::kExtern) return;
      const ExternOptions& o = OptionsOf(f);
      if (o.optimistic) return;
      if (o.options.empty()) disabled = true;
      if (o.options.size() == 1)
        for (int pf : o.options[0]) a.pre.push_back(pf);
    };
    if (g.pre.kind == GFormula::Kind::kAnd)
      for (const auto& c : g.pre.children) fold_extern(c);
    else
      fold_extern(g.pre);
    disabled_.push_back(disabled ? 1 : 0);
    AddEffects(g.effects, &a);
    std::sort(a.pre.begin(), a.pre.end());
    a.pre.erase(std::unique(a.pre.begin(), a.pre.end()), a.pre.end());
    a.owner = static_cast<int>(actions_.size());
    // Worlds mode: each world-conditional effect is a relaxed action of its own that needs
    // its condition to hold in the world; it stands for its ground action in the plan.
    // An effect on a member of a Kx group drops the group from the knowledge, so in a
    // state with such a group it only helps where its condition is known: it also has a
    // variant that needs the condition known, and the world variant is blocked there.
    for (const GEffect* e : a.conditional)
      for (bool in_world : {true, false}) {
        RAction c;
        c.pre = a.pre;
        for (int lit : e->condition_literals)
          c.pre.push_back(in_world ? WorldFact(lit / 2, (lit & 1) == 0)
                                   : Fact(lit / 2, (lit & 1) == 0));
        AddEffects(e->children, &c);
        std::sort(c.pre.begin(), c.pre.end());
        c.pre.erase(std::unique(c.pre.begin(), c.pre.end()), c.pre.end());
        c.owner = a.owner;
        // A move (when m: !m, L) keeps the group (Evaluator::ApplyEffects).
        const bool move =
            e->condition_literals.size() == 1 && (e->condition_literals[0] & 1) == 0 &&
            e->children.size() == 2 &&
            std::any_of(e->children.begin(), e->children.end(), [&](const GEffect& x) {
              return x.add && !x.positive && x.index * 2 == e->condition_literals[0];
            });
        if (in_world && !move)
          for (const auto& child : e->children) c.touches.push_back(child.index);
        conditional_actions.push_back(std::move(c));
      }
    a.conditional.clear();
    actions_.push_back(std::move(a));
  }
  for (auto& c : conditional_actions) {
    disabled_.push_back(disabled_[static_cast<std::size_t>(c.owner)]);
    actions_.push_back(std::move(c));
  }
  // Goal literal facts (top-level conjunction) for the restore penalty.
  const GFormula& goal = model_->goal();
  const auto collect = [&](const GFormula& f) {
    if (f.kind == GFormula::Kind::kLit) goal_facts_.push_back(Fact(f.index, f.positive));
    if (f.kind == GFormula::Kind::kEq && f.positive && f.args[0].kind == GTerm::Kind::kFTerm &&
        f.args[1].kind == GTerm::Kind::kConst)
      goal_facts_.push_back(PairFact(f.args[0].index, f.args[1].index));
  };
  if (goal.kind == GFormula::Kind::kAnd)
    for (const auto& c : goal.children) collect(c);
  else
    collect(goal);
  // Function values known initially.
  const KState& init = model_->initial_state();
  for (std::size_t ft = 0; ft < init.values.size(); ++ft)
    if (init.values[ft] != kUnknown && init.values[ft] < model_->num_objects())
      PairFact(static_cast<int>(ft), init.values[ft]);
  // The goal's extern queries add function-value facts: analyse them before sizing.
  const std::function<void(const GFormula&)> analyse = [&](const GFormula& f) {
    if (f.kind == GFormula::Kind::kExtern) OptionsOf(f);
    for (const auto& c : f.children) analyse(c);
  };
  analyse(goal);
  pre_of_.assign(static_cast<std::size_t>(num_facts_), {});
  achievers_.assign(static_cast<std::size_t>(num_facts_), {});
  for (std::size_t i = 0; i < actions_.size(); ++i) {
    if (disabled_[i]) continue;
    if (actions_[i].pre.empty()) no_pre_actions_.push_back(static_cast<int>(i));
    for (int f : actions_[i].pre)
      pre_of_[static_cast<std::size_t>(f)].push_back(static_cast<int>(i));
    for (int f : actions_[i].add)
      achievers_[static_cast<std::size_t>(f)].push_back(static_cast<int>(i));
    for (int atom : actions_[i].sense)
      for (bool v : {true, false})
        achievers_[static_cast<std::size_t>(Fact(atom, v))].push_back(static_cast<int>(i));
  }
  owner_seen_.assign(model_->actions().size(), -1);
  known_of_world_fact_.assign(static_cast<std::size_t>(num_facts_), -1);
  for (int k : world_known_)
    known_of_world_fact_[static_cast<std::size_t>(world_fact_[static_cast<std::size_t>(k)])] = k;
  cost_.resize(static_cast<std::size_t>(num_facts_));
  supporter_.resize(static_cast<std::size_t>(num_facts_));
  in_state_.resize(static_cast<std::size_t>(num_facts_));
  remaining_.resize(actions_.size());
  sum_.resize(actions_.size());
}

int RelaxedHeuristic::FormulaCost(const GFormula& f, const KState& s) {
  switch (f.kind) {
    case GFormula::Kind::kTrue:
      return 0;
    case GFormula::Kind::kFalse:
      return kInfinity;
    case GFormula::Kind::kLit:
      if (goal_in_world_ && world_value_[static_cast<std::size_t>(f.index)] == (f.positive ? 1 : 0))
        return 0;
      return cost_[static_cast<std::size_t>(Fact(f.index, f.positive))];
    case GFormula::Kind::kKw:
      if (eval_->InKw(s, f.index)) return 0;
      return std::min(cost_[static_cast<std::size_t>(Fact(f.index, true))],
                      cost_[static_cast<std::size_t>(Fact(f.index, false))]);
    case GFormula::Kind::kEq:
      if (f.positive && f.args[0].kind == GTerm::Kind::kFTerm &&
          f.args[1].kind == GTerm::Kind::kConst) {
        auto it = pair_index_.find({f.args[0].index, f.args[1].index});
        return it == pair_index_.end() ? kInfinity : cost_[static_cast<std::size_t>(it->second)];
      }
      return 0;
    case GFormula::Kind::kAnd: {
      long total = 0;
      for (const auto& c : f.children) {
        total += FormulaCost(c, s);
        if (total >= kInfinity) return kInfinity;
      }
      return static_cast<int>(total);
    }
    case GFormula::Kind::kOr: {
      int best = kInfinity;
      for (const auto& c : f.children) best = std::min(best, FormulaCost(c, s));
      return best;
    }
    case GFormula::Kind::kExtern: {
      const ExternOptions& o = OptionsOf(f);
      if (o.optimistic) return 0;
      int best = kInfinity;
      for (const auto& option : o.options) best = std::min(best, OptionCost(option));
      return best;
    }
    default:
      return 0;  // negated knowledge, Kv, dynamic and other extern queries: optimistic
  }
}

int RelaxedHeuristic::OptionCost(const std::vector<int>& option) const {
  long total = 0;
  for (int pf : option) total += cost_[static_cast<std::size_t>(pf)];
  return static_cast<int>(std::min<long>(total, kInfinity));
}

const RelaxedHeuristic::ExternOptions& RelaxedHeuristic::OptionsOf(const GFormula& f) {
  auto [it, fresh] = extern_options_.try_emplace(&f);
  ExternOptions& out = it->second;
  if (!fresh || !f.cached) return out;
  // Enumerate the values of the function-term arguments (at most kMaxAssignments
  // combinations) and ask the memoised extern with constants: its answer depends on its
  // arguments only, so the true assignments are exactly the ways to satisfy the query.
  constexpr std::size_t kMaxAssignments = 256;
  std::vector<const std::vector<int>*> domains;
  std::size_t combinations = 1;
  for (const auto& a : f.args) {
    if (a.kind == GTerm::Kind::kConst) continue;
    if (a.kind != GTerm::Kind::kFTerm) return out;
    domains.push_back(&model_->objects_of_type(model_->fterm_value_type(a.index)));
    combinations *= domains.back()->size();
    if (combinations > kMaxAssignments) return out;
  }
  out.optimistic = false;
  GFormula query = f;
  std::vector<std::size_t> pick(domains.size(), 0);
  const KState& any_state = model_->initial_state();
  for (std::size_t c = 0; c < combinations; ++c) {
    std::vector<int> option;
    std::size_t k = 0, rest = c;
    for (std::size_t i = 0; i < f.args.size(); ++i) {
      if (f.args[i].kind == GTerm::Kind::kConst) continue;
      const auto& dom = *domains[k++];
      const int v = dom[rest % dom.size()];
      rest /= dom.size();
      query.args[i].kind = GTerm::Kind::kConst;
      query.args[i].index = v;
      query.args[i].args.clear();
      option.push_back(PairFact(f.args[i].index, v));
    }
    if (eval_->Holds(query, any_state)) out.options.push_back(std::move(option));
  }
  return out;
}

void RelaxedHeuristic::MarkFormula(const GFormula& f, const KState& s, std::vector<int>* marked) {
  switch (f.kind) {
    case GFormula::Kind::kLit:
      if (goal_in_world_ && world_value_[static_cast<std::size_t>(f.index)] == (f.positive ? 1 : 0))
        return;
      marked->push_back(Fact(f.index, f.positive));
      return;
    case GFormula::Kind::kKw: {
      if (eval_->InKw(s, f.index)) return;
      const int t = Fact(f.index, true), n = Fact(f.index, false);
      marked->push_back(
          cost_[static_cast<std::size_t>(t)] <= cost_[static_cast<std::size_t>(n)] ? t : n);
      return;
    }
    case GFormula::Kind::kEq:
      if (f.positive && f.args[0].kind == GTerm::Kind::kFTerm &&
          f.args[1].kind == GTerm::Kind::kConst) {
        auto it = pair_index_.find({f.args[0].index, f.args[1].index});
        if (it != pair_index_.end()) marked->push_back(it->second);
      }
      return;
    case GFormula::Kind::kExtern: {
      const ExternOptions& o = OptionsOf(f);
      const std::vector<int>* best = nullptr;
      int best_cost = kInfinity;
      for (const auto& option : o.options)
        if (const int c = OptionCost(option); !best || c < best_cost) best = &option, best_cost = c;
      if (best) marked->insert(marked->end(), best->begin(), best->end());
      return;
    }
    case GFormula::Kind::kAnd:
      for (const auto& c : f.children) MarkFormula(c, s, marked);
      return;
    case GFormula::Kind::kOr: {
      const GFormula* best = nullptr;
      int best_cost = kInfinity;
      for (const auto& c : f.children) {
        const int cc = FormulaCost(c, s);
        if (!best || cc < best_cost) best = &c, best_cost = cc;
      }
      if (best) MarkFormula(*best, s, marked);
      return;
    }
    default:
      return;
  }
}

bool RelaxedHeuristic::MakeWorld(const KState& s, const std::vector<std::vector<int>>& open,
                                 int j) {
  std::size_t widest = 0;
  for (const auto& g : open) widest = std::max(widest, g.size());
  const std::size_t worlds = std::min<std::size_t>(kMaxWorlds, widest);
  // World j prefers member j of every group (spread over the widest group when capped);
  // groups are decided in order, each choice unit-propagated over the groups and clauses,
  // so linked groups (blocks: clear / on) give consistent worlds.
  const std::size_t pick = static_cast<std::size_t>(j) * widest / worlds;
  const auto value = [&](int lit) {
    const signed char v = world_value_[static_cast<std::size_t>(lit / 2)];
    return v < 0 ? -1 : ((lit & 1) ? 1 - v : v);
  };
  const auto propagate = [&]() {
    bool changed = true;
    while (changed) {
      changed = false;
      for (const auto& g : s.kx) {
        int n_true = 0, n_open = 0, last = -1;
        for (int m : g) {
          const signed char v = world_value_[static_cast<std::size_t>(m)];
          if (v == 1) ++n_true;
          if (v < 0) ++n_open, last = m;
        }
        if (n_true > 1 || (n_true == 0 && n_open == 0)) return false;
        if (n_true == 1 && n_open > 0) {
          for (int m : g)
            if (world_value_[static_cast<std::size_t>(m)] < 0)
              world_value_[static_cast<std::size_t>(m)] = 0;
          changed = true;
        } else if (n_true == 0 && n_open == 1) {
          world_value_[static_cast<std::size_t>(last)] = 1;
          changed = true;
        }
      }
      for (const auto& c : s.clauses) {
        int unset = -1, n_unset = 0;
        bool satisfied = false;
        for (int lit : c) {
          const int v = value(lit);
          if (v == 1) {
            satisfied = true;
            break;
          }
          if (v < 0) ++n_unset, unset = lit;
        }
        if (satisfied) continue;
        if (n_unset == 0) return false;
        if (n_unset == 1) {
          world_value_[static_cast<std::size_t>(unset / 2)] = (unset & 1) ? 0 : 1;
          changed = true;
        }
      }
    }
    return true;
  };
  // The other groups' choices follow the widest group's member's slot in its whole group
  // (known-false members included), not its position among the open ones: removing one
  // member of the widest group (a case sensed away) leaves the other worlds as they were.
  // Another group takes the member of the same slot in its whole group, or the next open
  // one after it: the worlds spread over every group's members as world j taking member j
  // of each would (pairing by a hash of the member lets two worlds agree on every other
  // group: wumpus' and egrid's estimates then miss cases).
  std::size_t key = pick, wide = open.size();
  for (std::size_t g = 0; g < open.size(); ++g)
    if (open[g].size() == widest) {
      wide = g;
      const auto& whole = s.kx[g];
      key = static_cast<std::size_t>(std::find(whole.begin(), whole.end(), open[g][pick % widest]) -
                                     whole.begin());
      break;
    }
  auto& candidates = candidates_;
  bool settled = false;  // propagated since the last choice
  for (std::size_t g = 0; g < open.size(); ++g) {
    candidates.clear();
    bool decided = false;
    for (int m : open[g]) {
      const signed char v = world_value_[static_cast<std::size_t>(m)];
      if (v == 1) decided = true;
      if (v < 0) candidates.push_back(m);
    }
    if (decided || candidates.empty()) continue;
    if (g == wide) {
      world_value_[static_cast<std::size_t>(candidates[pick % candidates.size()])] = 1;
    } else {
      const auto& whole = s.kx[g];
      std::size_t slot = key % whole.size();
      while (world_value_[static_cast<std::size_t>(whole[slot])] >= 0)
        slot = (slot + 1) % whole.size();
      world_value_[static_cast<std::size_t>(whole[slot])] = 1;
    }
    if (!propagate()) return false;
    settled = true;
  }
  return settled || propagate();
}

int RelaxedHeuristic::Evaluate(const KState& s, std::vector<int>* helpful) {
  if (const auto it = cache_.find(s); it != cache_.end()) {
    if (helpful) *helpful = it->second.helpful;
    return it->second.h;
  }
  std::vector<int> computed;
  const int h = Compute(s, &computed);
  if (cache_bytes_ > kCacheBytes) {
    cache_.clear();
    if (memory_) *memory_ -= cache_bytes_;
    cache_bytes_ = 0;
  }
  const std::size_t entry = s.bytes() + computed.size() * sizeof(int) + 64;
  cache_bytes_ += entry;
  if (memory_) *memory_ += entry;
  if (helpful) *helpful = computed;
  cache_.emplace(s, Cached{h, std::move(computed)});
  return h;
}

int RelaxedHeuristic::Compute(const KState& s, std::vector<int>* helpful) {
  if (helpful) helpful->clear();
  std::vector<int> plan;
  int extra = 0;
  const auto dead_end = [&] {
    if (sound_) return kInfinity;
    // Not provably dead (the relaxation misses some effects): every applicable action is
    // "helpful", so hill-climbing can still look around.
    if (helpful) {
      helpful->clear();
      for (std::size_t a = 0; a < model_->actions().size(); ++a) {
        bool now = true;
        for (int p : actions_[a].pre) now = now && in_state_[static_cast<std::size_t>(p)];
        if (now) helpful->push_back(static_cast<int>(a));
      }
    }
    return 1000000;
  };
  if (!worlds_ || s.kx.empty()) {
    if (worlds_) world_value_.assign(static_cast<std::size_t>(num_atoms_), -1);
    if (!RelaxedPlan(s, false, true, &plan, &extra, helpful)) return dead_end();
    return static_cast<int>(plan.size()) + extra;
  }
  std::vector<std::vector<int>> open;
  std::size_t widest = 0;
  for (const auto& g : s.kx) {
    open.emplace_back();
    for (int a : g)
      if (!eval_->KnownFalse(s, a)) open.back().push_back(a);
    widest = std::max(widest, open.back().size());
  }
  std::vector<signed char> base(static_cast<std::size_t>(num_atoms_), -1);
  for (int a = 0; a < num_atoms_; ++a) {
    if (eval_->KnownTrue(s, a)) base[static_cast<std::size_t>(a)] = 1;
    if (eval_->KnownFalse(s, a)) base[static_cast<std::size_t>(a)] = 0;
  }
  const int worlds = static_cast<int>(std::min<std::size_t>(kMaxWorlds, widest));
  kx_member_.assign(static_cast<std::size_t>(num_atoms_), 0);
  for (const auto& g : s.kx)
    for (int a : g) kx_member_[static_cast<std::size_t>(a)] = 1;
  ++stamp_;
  int actions = 0, extra_max = 0;
  bool any = false, failed = false;
  std::vector<int> world_helpful;
  std::vector<char> helpful_seen(helpful ? model_->actions().size() : 0, 0);
  // Worlds where the goal already holds need no plan; of the others, at most
  // kMaxPlannedWorlds spread evenly are planned and their union scaled to all of them.
  std::vector<int> unsatisfied;
  for (int j = 0; j < worlds; ++j) {
    world_value_ = base;
    if (MakeWorld(s, open, j) && !GoalHoldsInWorld(model_->goal(), s)) unsatisfied.push_back(j);
  }
  const std::size_t planned = std::min<std::size_t>(kMaxPlannedWorlds, unsatisfied.size());
  for (std::size_t k = 0; k < planned; ++k) {
    world_value_ = base;
    MakeWorld(s, open, unsatisfied[k * unsatisfied.size() / planned]);
    if (!RelaxedPlan(s, true, k == 0, &plan, &extra, helpful ? &world_helpful : nullptr)) {
      failed = true;
      continue;
    }
    any = true;
    for (int a : plan) {
      int& seen =
          owner_seen_[static_cast<std::size_t>(actions_[static_cast<std::size_t>(a)].owner)];
      if (seen != stamp_) seen = stamp_, ++actions;
    }
    extra_max = std::max(extra_max, extra);
    if (helpful)
      for (int b : world_helpful)
        if (!helpful_seen[static_cast<std::size_t>(b)]) {
          helpful_seen[static_cast<std::size_t>(b)] = 1;
          helpful->push_back(b);
        }
  }
  if (!any) {
    // No world could be built, none reaches the goal, or the goal holds in every world but
    // is not known yet: the plain relaxation decides.
    if (!RelaxedPlan(s, false, true, &plan, &extra, helpful)) return dead_end();
    return std::max(1, static_cast<int>(plan.size()) + extra);
  }
  if (planned < unsatisfied.size())
    actions = static_cast<int>((static_cast<long>(actions) * static_cast<long>(unsatisfied.size()) +
                                static_cast<long>(planned) - 1) /
                               static_cast<long>(planned));
  const int h = actions + extra_max;
  return failed ? std::max(h, 1) : h;
}

bool RelaxedHeuristic::GoalHoldsInWorld(const GFormula& f, const KState& s) {
  switch (f.kind) {
    case GFormula::Kind::kLit:
      return world_value_[static_cast<std::size_t>(f.index)] == (f.positive ? 1 : 0);
    case GFormula::Kind::kAnd:
      for (const auto& c : f.children)
        if (!GoalHoldsInWorld(c, s)) return false;
      return true;
    case GFormula::Kind::kOr:
      for (const auto& c : f.children)
        if (GoalHoldsInWorld(c, s)) return true;
      return false;
    default:
      return eval_->Holds(f, s);
  }
}

bool RelaxedHeuristic::RelaxedPlan(const KState& s, bool in_world, bool rebuild_rules,
                                   std::vector<int>* plan_out, int* extra,
                                   std::vector<int>* helpful) {
  if (helpful) helpful->clear();
  plan_out->clear();
  *extra = 0;
  std::fill(cost_.begin(), cost_.end(), kInfinity);
  std::fill(supporter_.begin(), supporter_.end(), -1);
  std::fill(in_state_.begin(), in_state_.end(), 0);
  auto& queue = queue_;  // a min-heap of (cost, fact)
  queue.clear();
  const auto reach = [&](int f, int c, int sup) {
    if (c < cost_[static_cast<std::size_t>(f)]) {
      cost_[static_cast<std::size_t>(f)] = c;
      supporter_[static_cast<std::size_t>(f)] = sup;
      queue.push_back({c, f});
      std::push_heap(queue.begin(), queue.end(), std::greater<>());
    }
  };
  for (int a = 0; a < num_atoms_; ++a) {
    if (eval_->KnownTrue(s, a)) in_state_[static_cast<std::size_t>(Fact(a, true))] = 1;
    if (eval_->KnownFalse(s, a)) in_state_[static_cast<std::size_t>(Fact(a, false))] = 1;
  }
  for (const auto& [key, pf] : pair_index_)
    if (s.values[static_cast<std::size_t>(key.first)] == key.second)
      in_state_[static_cast<std::size_t>(pf)] = 1;
  // A condition literal holds in the world if the world (or the knowledge) says so; it is
  // also reached whenever its literal becomes known (supporter kFromKnown).
  constexpr int kFromKnown = -1000000000;
  for (std::size_t w = 0; w < world_known_.size(); ++w) {
    const int lit = world_atom_[w];
    const int f = world_fact_[static_cast<std::size_t>(world_known_[w])];
    const bool holds =
        in_state_[static_cast<std::size_t>(world_known_[w])] ||
        (in_world && world_value_[static_cast<std::size_t>(lit / 2)] == ((lit & 1) ? 0 : 1));
    in_state_[static_cast<std::size_t>(f)] = holds ? 1 : 0;
  }
  for (int f = 0; f < num_facts_; ++f)
    if (in_state_[static_cast<std::size_t>(f)]) reach(f, 0, -1);
  // The outcomes a sensing action may give: the world's value where the world decides the
  // atom, otherwise both (optimistic).
  const auto sensed = [&](int atom, int cost, int sup) {
    const signed char v = in_world ? world_value_[static_cast<std::size_t>(atom)] : -1;
    if (v != 0) reach(Fact(atom, true), cost, sup);
    if (v != 1) reach(Fact(atom, false), cost, sup);
  };
  // Pending sensing and unresolved Kx: both outcomes reachable at cost 1 (optimistic).
  for (int a = 0; a < num_atoms_; ++a)
    if (eval_->InKw(s, a) && !eval_->KnownTrue(s, a) && !eval_->KnownFalse(s, a)) sensed(a, 1, -1);
  // Unresolved Kx groups and clauses relax to unit-propagation rules of cost 0: a member
  // is known true once the others are known false, known false once another is true; a
  // clause literal is known once every other literal is known false. (A world decides
  // every group: there, sensing gives the world's values and the group rules add nothing.)
  const auto lit_fact = [&](int lit) { return Fact(lit / 2, (lit & 1) == 0); };
  if (rebuild_rules) {
    rules_.clear();
    rules_of_.clear();
    if (!in_world)
      for (const auto& g : s.kx)
        for (int a : g) {
          Rule r{{}, Fact(a, true), 0, 0};
          for (int b : g)
            if (b != a) {
              r.pre.push_back(Fact(b, false));
              rules_.push_back({{Fact(b, true)}, Fact(a, false), 0, 0});
            }
          rules_.push_back(std::move(r));
        }
    for (const auto& c : s.clauses)
      for (int lit : c) {
        Rule r{{}, lit_fact(lit), 0, 0};
        for (int other : c)
          if (other != lit) r.pre.push_back(lit_fact(other ^ 1));
        rules_.push_back(std::move(r));
      }
    for (std::size_t i = 0; i < rules_.size(); ++i)
      for (int f : rules_[i].pre) rules_of_[f].push_back(static_cast<int>(i));
  }
  for (auto& r : rules_) {
    r.remaining = static_cast<int>(r.pre.size());
    r.sum = 0;
  }
  auto& rules = rules_;
  auto& rules_of = rules_of_;
  const auto rule_supporter = [](std::size_t i) { return -2 - static_cast<int>(i); };
  for (std::size_t i = 0; i < actions_.size(); ++i) {
    remaining_[i] = static_cast<int>(actions_[i].pre.size());
    sum_[i] = 0;
  }
  if (in_world)
    for (std::size_t i = model_->actions().size(); i < actions_.size(); ++i)
      for (int atom : actions_[i].touches)
        if (kx_member_[static_cast<std::size_t>(atom)]) remaining_[i] = kInfinity;  // never fires
  // Sensing an atom that is already known teaches nothing.
  const auto fire = [&](int a, int cost) {
    const RAction& ra = actions_[static_cast<std::size_t>(a)];
    for (int q : ra.add) reach(q, cost, a);
    for (int atom : ra.sense)
      if (!in_state_[static_cast<std::size_t>(Fact(atom, true))] &&
          !in_state_[static_cast<std::size_t>(Fact(atom, false))])
        sensed(atom, cost, a);
  };
  for (int a : no_pre_actions_)
    if (remaining_[static_cast<std::size_t>(a)] == 0) fire(a, 1);
  while (!queue.empty()) {
    std::pop_heap(queue.begin(), queue.end(), std::greater<>());
    const auto [c, f] = queue.back();
    queue.pop_back();
    if (c != cost_[static_cast<std::size_t>(f)]) continue;
    if (f < 2 * num_atoms_ && world_fact_[static_cast<std::size_t>(f)] >= 0)
      reach(world_fact_[static_cast<std::size_t>(f)], c, kFromKnown);
    if (!rules.empty()) {
      auto it = rules_of.find(f);
      if (it != rules_of.end())
        for (int ri : it->second) {
          Rule& r = rules[static_cast<std::size_t>(ri)];
          if (r.remaining <= 0) continue;
          r.sum = std::min(kInfinity, r.sum + c);
          if (--r.remaining == 0) reach(r.add, r.sum, rule_supporter(static_cast<std::size_t>(ri)));
        }
    }
    for (int a : pre_of_[static_cast<std::size_t>(f)]) {
      auto& rem = remaining_[static_cast<std::size_t>(a)];
      if (rem <= 0) continue;
      sum_[static_cast<std::size_t>(a)] =
          std::min(kInfinity, sum_[static_cast<std::size_t>(a)] + c);
      if (--rem == 0) {
        fire(a, std::min(kInfinity - 1, 1 + sum_[static_cast<std::size_t>(a)]));
      }
    }
  }
  const GFormula& goal = model_->goal();
  goal_in_world_ = in_world;
  const bool reachable = FormulaCost(goal, s) < kInfinity;
  // Relaxed plan extraction along best supporters.
  std::vector<int> open;
  if (reachable) MarkFormula(goal, s, &open);
  goal_in_world_ = false;
  if (!reachable) return false;
  auto& fact_done = fact_done_;
  fact_done.assign(static_cast<std::size_t>(num_facts_), 0);
  auto& in_plan = in_plan_;
  in_plan.assign(actions_.size(), 0);
  std::vector<int>& plan = *plan_out;
  while (!open.empty()) {
    const int f = open.back();
    open.pop_back();
    if (fact_done[static_cast<std::size_t>(f)]) continue;
    fact_done[static_cast<std::size_t>(f)] = 1;
    if (in_state_[static_cast<std::size_t>(f)]) continue;
    const int a = supporter_[static_cast<std::size_t>(f)];
    if (a == kFromKnown) {  // a condition literal that holds once it is known
      open.push_back(known_of_world_fact_[static_cast<std::size_t>(f)]);
      continue;
    }
    if (a <= -2) {  // derived by a rule: its premises are needed, the rule costs nothing
      for (int p : rules[static_cast<std::size_t>(-2 - a)].pre) open.push_back(p);
      continue;
    }
    if (a < 0 || in_plan[static_cast<std::size_t>(a)]) continue;
    in_plan[static_cast<std::size_t>(a)] = 1;
    plan.push_back(a);
    for (int p : actions_[static_cast<std::size_t>(a)].pre) open.push_back(p);
  }
  int& h = *extra;
  // A fact that several relaxed-plan actions need and consume (a gripper's handEmpty) must
  // be restored between them: one more action per extra consumer.
  {
    std::map<int, int> consumers;
    for (int a : plan) {
      const RAction& ra = actions_[static_cast<std::size_t>(a)];
      for (int p : ra.pre)
        if (std::find(ra.del.begin(), ra.del.end(), p) != ra.del.end()) ++consumers[p];
    }
    for (const auto& [fact, c] : consumers) h += c - 1;
  }
  // Goals that hold now but the relaxed plan destroys must be restored.
  if (!goal_facts_.empty()) {
    auto& deleted = deleted_;
    deleted.assign(static_cast<std::size_t>(num_facts_), 0);
    for (int a : plan)
      for (int d : actions_[static_cast<std::size_t>(a)].del)
        deleted[static_cast<std::size_t>(d)] = 1;
    for (int g : goal_facts_) {
      if (!in_state_[static_cast<std::size_t>(g)] || !deleted[static_cast<std::size_t>(g)])
        continue;
      int best = kInfinity;
      for (int a : achievers_[static_cast<std::size_t>(g)]) {
        int unmet = 0;
        for (int p : actions_[static_cast<std::size_t>(a)].pre)
          unmet += !in_state_[static_cast<std::size_t>(p)];
        best = std::min(best, 1 + unmet);
      }
      if (best < kInfinity) h += best;
    }
  }
  if (helpful) {
    // FF's helpful actions: applicable actions that add a fact the relaxed plan needs at
    // its first layer (a needed fact whose best supporter is applicable now). A
    // world-conditional effect stands for its ground action.
    std::vector<char> seen(actions_.size(), 0);
    for (int a : plan) {
      bool now = true;
      for (int p : actions_[static_cast<std::size_t>(a)].pre)
        if (!in_state_[static_cast<std::size_t>(p)]) {
          now = false;
          break;
        }
      if (!now) continue;
      std::vector<int> adds = actions_[static_cast<std::size_t>(a)].add;
      for (int atom : actions_[static_cast<std::size_t>(a)].sense) {
        adds.push_back(Fact(atom, true));
        adds.push_back(Fact(atom, false));
      }
      for (int f : adds) {
        if (in_state_[static_cast<std::size_t>(f)] || !fact_done[static_cast<std::size_t>(f)])
          continue;
        for (int b : achievers_[static_cast<std::size_t>(f)]) {
          const int owner = actions_[static_cast<std::size_t>(b)].owner;
          if (seen[static_cast<std::size_t>(owner)]) continue;
          bool applicable = true;
          for (int p : actions_[static_cast<std::size_t>(b)].pre)
            if (!in_state_[static_cast<std::size_t>(p)]) {
              applicable = false;
              break;
            }
          if (applicable) {
            seen[static_cast<std::size_t>(owner)] = 1;
            helpful->push_back(owner);
          }
        }
      }
    }
    // Helpful actions that destroy a fact true now that the relaxed plan needs later (a
    // precondition of a relaxed-plan action not applicable yet, or a goal) go last:
    // putting a block onto the place another goal needs clear is a trap.
    std::vector<char> needed_later(static_cast<std::size_t>(num_facts_), 0);
    for (int g : goal_facts_) needed_later[static_cast<std::size_t>(g)] = 1;
    for (int a : plan) {
      const auto& pre = actions_[static_cast<std::size_t>(a)].pre;
      bool now = true;
      for (int p : pre) now = now && in_state_[static_cast<std::size_t>(p)];
      if (!now)
        for (int p : pre) needed_later[static_cast<std::size_t>(p)] = 1;
    }
    std::stable_partition(helpful->begin(), helpful->end(), [&](int b) {
      for (int d : actions_[static_cast<std::size_t>(b)].del)
        if (in_state_[static_cast<std::size_t>(d)] && needed_later[static_cast<std::size_t>(d)])
          return false;
      return true;
    });
  }
  // Worlds mode counts distinct ground actions (the caller's union); here, one plan.
  if (worlds_) {
    std::sort(plan.begin(), plan.end(), [&](int x, int y) {
      return actions_[static_cast<std::size_t>(x)].owner <
             actions_[static_cast<std::size_t>(y)].owner;
    });
    plan.erase(std::unique(plan.begin(), plan.end(),
                           [&](int x, int y) {
                             return actions_[static_cast<std::size_t>(x)].owner ==
                                    actions_[static_cast<std::size_t>(y)].owner;
                           }),
               plan.end());
  }
  return true;
}

}  // namespace kaboum::planner::internal
