// Iterative deepening over the height of the plan tree, depth-first with a transposition table
// that keeps failure bounds across iterations.

#include <algorithm>
#include <functional>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "search_internal.h"

namespace kaboum::planner::internal {

// Height of a solution of height <= bound below s, or kInf.
int IterativeDeepening::Ids(const KState& s, int bound, bool* cutoff, bool* cycle) {
  auto [it, fresh] = tt_.try_emplace(s);
  TTEntry& entry = it->second;
  if (fresh) {
    ++stats_.generated;
    stats_.stored_states = tt_.size();
    memory_ += s.bytes() + sizeof(TTEntry) + 32;
  }
  if (entry.solved_cost <= bound) return entry.solved_cost;
  if (entry.fail_bound >= bound) return kInf;
  if (entry.cycle_iteration == iteration_ && entry.cycle_fail_bound >= bound) {
    // Failed earlier in this iteration below a cycle: path-dependent, so only trusted
    // within the iteration, and it still counts as a cutoff (never proves unsolvable).
    *cutoff = *cutoff || entry.cycle_cutoff;
    *cycle = true;
    return kInf;
  }
  if (entry.on_path) {
    *cycle = true;
    return kInf;
  }
  if (IsGoal(s)) {
    entry.solved_cost = 0;
    return 0;
  }
  if (bound <= 0) {
    *cutoff = true;
    return kInf;
  }
  CheckLimits();
  ++stats_.expansions;
  entry.on_path = true;
  std::vector<Move> moves = Moves(s);
  bool sub_cycle = false;
  int best = kInf, best_move = -1;
  for (std::size_t m = 0; m < moves.size() && best == kInf; ++m) {
    const bool is_action = moves[m].action >= 0;
    if (is_action && moves[m].children[0] == s) continue;  // no change: never useful
    const int child_bound = is_action ? bound - 1 : bound;
    int height = 0;
    for (const auto& c : moves[m].children) {
      const int r = Ids(c, child_bound, cutoff, &sub_cycle);
      if (r >= kInf) {
        height = kInf;
        break;
      }
      height = std::max(height, r);
    }
    if (height < kInf) {
      best = height + (is_action ? 1 : 0);
      best_move = static_cast<int>(m);
    }
  }
  TTEntry& e = tt_.find(s)->second;
  e.on_path = false;
  if (best < kInf) {
    e.solved_cost = best;
    e.move = best_move;
  } else if (!sub_cycle) {
    e.fail_bound = std::max(e.fail_bound, bound);
  } else {
    e.cycle_iteration = iteration_;
    e.cycle_fail_bound = bound;
    e.cycle_cutoff = true;
  }
  *cycle = *cycle || sub_cycle;
  return best;
}

bool IterativeDeepening::Run(PlanResult* result) {
  const KState& init = model_.initial_state();
  for (int bound = 0; bound <= options_.max_depth; ++bound) {
    iteration_ = bound;
    bool cutoff = false, cycle = false;
    const int r = Ids(init, bound, &cutoff, &cycle);
    if (r < kInf) {
      result->status = PlanStatus::kSolved;
      result->plan = ExtractIdsPlan();
      return true;
    }
    if (!cutoff) {
      result->status = PlanStatus::kUnsolvable;
      return true;
    }
  }
  throw Stop{PlanStatus::kLimitReached, "depth"};
}

PlanTree IterativeDeepening::ExtractIdsPlan() {
  PlanTree plan;
  std::unordered_map<KState, std::size_t, internal::KStateHash, KStateEq> made;
  std::function<std::size_t(const KState&)> build = [&](const KState& s) -> std::size_t {
    if (auto it = made.find(s); it != made.end()) return it->second;
    const std::size_t me = plan.nodes.size();
    plan.nodes.emplace_back();
    made[s] = me;
    const TTEntry& entry = tt_.at(s);
    if (entry.solved_cost == 0 && IsGoal(s)) {
      plan.nodes[me].kind = PlanNode::Kind::kGoal;
      return me;
    }
    std::vector<Move> moves = Moves(s);
    KABOUM_DEMAND(entry.move >= 0 && entry.move < static_cast<int>(moves.size()));
    Move& m = moves[static_cast<std::size_t>(entry.move)];
    if (m.action >= 0) {
      const GroundAction& a = model_.actions()[static_cast<std::size_t>(m.action)];
      SetAction(a, &plan.nodes[me]);
      const std::size_t next = build(m.children[0]);
      plan.nodes[me].next = next;
    } else {
      plan.nodes[me].kind = PlanNode::Kind::kBranch;
      plan.nodes[me].observation = m.observation;
      for (std::size_t k = 0; k < m.children.size(); ++k) {
        const std::size_t child = build(m.children[k]);
        plan.nodes[me].branches.push_back({m.outcomes[k], child});
      }
    }
    return me;
  };
  plan.root = build(model_.initial_state());
  return plan;
}

}  // namespace kaboum::planner::internal
