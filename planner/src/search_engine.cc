// The state shared by the search engines: successor moves (actions and pending sensing
// branches), goal test, limits and the lazily built heuristic.

#include <algorithm>
#include <functional>

#include "search_internal.h"

namespace kaboum::planner::internal {

SearchContext::SearchContext(const Task& task, const ExternRegistry& externs,
                             const SearchOptions& options, std::stop_token stop)
    : model(task), eval(model, externs), options(options), termination(options, std::move(stop)) {}

SearchEngine::SearchEngine(SearchContext& c)
    : model_(c.model),
      eval_(c.eval),
      options_(c.options),
      termination_(c.termination),
      stats_(c.stats),
      memory_(c.memory),
      heuristic_(c.heuristic) {}

void SearchEngine::CheckLimits() {
  if (auto stop = termination_.Reached(stats_.expansions, memory_)) throw *stop;
}

bool SearchEngine::IsGoal(const KState& s) {
  return !s.inconsistent && eval_.Holds(model_.goal(), s);
}

// A pending sensing outcome (Kw atom unknown in Kf, or Kv term without a value) as a
// branch move; false if there is none.
bool SearchEngine::PendingBranch(const KState& s, Move* out) {
  const std::size_t w = model_.words();
  for (std::size_t i = 0; i < w; ++i) {
    const std::uint64_t pending = s.bits[2 * w + i] & ~(s.bits[i] | s.bits[w + i]);
    if (!pending) continue;
    if (!out) return true;
    const int atom = static_cast<int>(i * 64 + static_cast<std::size_t>(__builtin_ctzll(pending)));
    Move& m = *out;
    m.observation = model_.AtomName(atom);
    for (bool value : {true, false}) {
      KState c = s;
      eval_.SetKnown(&c, atom, value);
      eval_.Normalise(&c);
      if (c.inconsistent) continue;  // this outcome contradicts what is known
      m.outcomes.push_back(value ? "true" : "false");
      m.children.push_back(std::move(c));
    }
    return true;
  }
  for (int ft = 0; ft < model_.num_fterms(); ++ft) {
    if (!eval_.InKv(s, ft) || s.values[static_cast<std::size_t>(ft)] != kUnknown) continue;
    if (!out) return true;
    Move& m = *out;
    m.observation = model_.FTermName(ft);
    for (int v : model_.objects_of_type(model_.fterm_value_type(ft))) {
      KState c = s;
      c.values[static_cast<std::size_t>(ft)] = v;
      eval_.Normalise(&c);
      m.outcomes.push_back(eval_.ValueName(v));
      m.children.push_back(std::move(c));
    }
    return true;
  }
  return false;
}

// The moves from a (non-goal) state: a branch if sensing is pending, else the actions.
std::vector<Move> SearchEngine::Moves(const KState& s) {
  std::vector<Move> moves;
  Move branch;
  if (PendingBranch(s, &branch)) {
    moves.push_back(std::move(branch));
    return moves;
  }
  const auto& actions = model_.actions();
  for (std::size_t i = 0; i < actions.size(); ++i) {
    if (!eval_.Applicable(actions[i], s)) continue;
    KState c = eval_.Apply(actions[i], s);
    if (c.inconsistent) continue;
    Move m;
    m.action = static_cast<int>(i);
    m.children.push_back(std::move(c));
    moves.push_back(std::move(m));
  }
  return moves;
}

RelaxedHeuristic& SearchEngine::Heuristic() {
  if (!heuristic_) heuristic_ = std::make_unique<RelaxedHeuristic>(eval_, UseWorlds(), &memory_);
  return *heuristic_;
}

bool SearchEngine::UseWorlds() const {
  if (options_.heuristic != HeuristicKind::kAuto)
    return options_.heuristic == HeuristicKind::kWorlds;
  const KState& init = model_.initial_state();
  if (!init.kx.empty() || !init.clauses.empty()) return true;
  const std::function<bool(const std::vector<internal::GEffect>&)> world_conditional =
      [&](const std::vector<internal::GEffect>& effects) {
        for (const auto& e : effects)
          if (e.kind == internal::GEffect::Kind::kWhenWorld || world_conditional(e.children))
            return true;
        return false;
      };
  for (const auto& a : model_.actions())
    if (world_conditional(a.effects)) return true;
  return false;
}

bool SearchEngine::Senses(const GroundAction& a) {
  return std::any_of(a.effects.begin(), a.effects.end(), [](const GEffect& e) {
    return e.kind == GEffect::Kind::kKw || e.kind == GEffect::Kind::kKv;
  });
}

void SearchEngine::SetAction(const GroundAction& a, PlanNode* node) const {
  node->kind = PlanNode::Kind::kAction;
  node->action = model_.domain().actions[static_cast<std::size_t>(a.schema)].name;
  for (int o : a.args)
    node->arguments.push_back(model_.task().object(static_cast<std::size_t>(o)).name);
}
}  // namespace kaboum::planner::internal
