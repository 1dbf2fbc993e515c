// Enforced hill-climbing (FF), per branch, falling back on the AND/OR graph search below a
// state where it is stuck.

#include <algorithm>
#include <deque>
#include <functional>
#include <unordered_map>

#include "search_internal.h"

namespace kaboum::planner::internal {

long HillClimbing::Ehc(KState s, PlanTree* plan, RelaxedHeuristic& heur, int guard) {
  if (guard > 256) return -1;
  long head = -1, tail = -1;
  const auto attach = [&](std::size_t idx) {
    if (tail < 0)
      head = static_cast<long>(idx);
    else
      plan->nodes[static_cast<std::size_t>(tail)].next = idx;
    tail = static_cast<long>(idx);
  };
  // The states this segment (since the last branch) has passed through: a committed
  // path that returns to one of them is a loop, cut out of the plan.
  struct Visited {
    KState state;
    std::size_t hash, plan_size;
    long head, tail;
  };
  std::vector<Visited> trail{{s, s.Hash(), plan->nodes.size(), head, tail}};
  struct Item {
    KState state;
    int parent;
    int action;
    bool expandable;
    std::vector<int> helpful;
    int depth;
  };
  // A segment (the actions since the last branch) that ends at a branch lies on every
  // path through that branch's outcomes: a shorter sequence of actions from its first state
  // that reaches the same state without passing a state that branches replaces it.
  // Hill-climbing's steps each take the first strictly better state over helpful actions, so
  // a segment may wander (colorballs' tour: five moves where three reach the same cell);
  // breadth-first search over every action, bounded by the segment's length and
  // kMaxShortenStates, finds the shortest. Only a segment where a step took several actions
  // (a plateau crossed) or cut a loop is searched, and not one that ends at the goal (its
  // length counts on one path only; STACKED-n's single segment would cost twice the plan).
  bool wandered = false;  // a step of the segment took several actions, or cut a loop
  const auto shorten = [&]() {
    const std::size_t length = trail.size() - 1;
    if (length < 2 || !wandered) return;
    struct Node {
      KState state;
      int parent, action;
      std::size_t depth;
    };
    std::vector<Node> nodes{{trail[0].state, -1, -1, 0}};
    std::unordered_map<std::size_t, std::vector<int>> index;
    index[trail[0].state.Hash()].push_back(0);
    int found = -1;
    for (std::size_t q = 0; q < nodes.size() && found < 0; ++q) {
      if (nodes[q].depth + 1 >= length) break;
      if (q > 0 && PendingBranch(nodes[q].state, nullptr)) continue;
      CheckLimits();
      for (std::size_t a = 0; a < model_.actions().size() && found < 0; ++a) {
        const GroundAction& act = model_.actions()[a];
        if (!eval_.Applicable(act, nodes[q].state)) continue;
        KState y = eval_.Apply(act, nodes[q].state);
        if (y.inconsistent) continue;
        const std::size_t hash = y.Hash();
        auto& bucket = index[hash];
        if (std::any_of(bucket.begin(), bucket.end(),
                        [&](int id) { return nodes[static_cast<std::size_t>(id)].state == y; }))
          continue;
        const bool target = y == s;
        bucket.push_back(static_cast<int>(nodes.size()));
        nodes.push_back(
            {std::move(y), static_cast<int>(q), static_cast<int>(a), nodes[q].depth + 1});
        if (target) found = static_cast<int>(nodes.size()) - 1;
      }
      if (nodes.size() > kMaxShortenStates) break;
    }
    if (found < 0) return;
    std::vector<int> actions;
    for (int i = found; nodes[static_cast<std::size_t>(i)].parent >= 0;
         i = nodes[static_cast<std::size_t>(i)].parent)
      actions.push_back(nodes[static_cast<std::size_t>(i)].action);
    std::reverse(actions.begin(), actions.end());
    plan->nodes.resize(trail[0].plan_size);
    head = trail[0].head;
    tail = trail[0].tail;
    for (int a : actions) {
      const std::size_t idx = plan->nodes.size();
      plan->nodes.emplace_back();
      SetAction(model_.actions()[static_cast<std::size_t>(a)], &plan->nodes[idx]);
      attach(idx);
    }
  };
  std::vector<int> helpful;
  while (true) {
    CheckLimits();
    if (IsGoal(s)) {
      plan->nodes.emplace_back();
      plan->nodes.back().kind = PlanNode::Kind::kGoal;
      attach(plan->nodes.size() - 1);
      return head;
    }
    Move branch;
    if (PendingBranch(s, &branch)) {
      shorten();
      const std::size_t idx = plan->nodes.size();
      plan->nodes.emplace_back();
      plan->nodes[idx].kind = PlanNode::Kind::kBranch;
      plan->nodes[idx].observation = branch.observation;
      attach(idx);
      ++stats_.expansions;
      for (std::size_t k = 0; k < branch.children.size(); ++k) {
        ++stats_.generated;
        const long child = Ehc(std::move(branch.children[k]), plan, heur, guard + 1);
        if (child < 0) return -1;
        plan->nodes[idx].branches.push_back({branch.outcomes[k], static_cast<std::size_t>(child)});
      }
      return head;
    }
    ++stats_.evaluations;
    const int h0 = heur.Evaluate(s, &helpful);
    if (h0 >= RelaxedHeuristic::kInfinity) return -1;
    std::vector<Item> items;
    std::unordered_map<std::size_t, std::vector<int>> seen;
    int found = -1;
    // A state that branches on a sensed outcome is taken at once when every outcome is
    // strictly better; one that is no worse (progress: branching only adds knowledge)
    // only when no non-branching state of its layer is strictly better: a deterministic
    // action done before a branch appears once in the plan tree, after it once per
    // outcome. Among the layer's branches, the one whose hardest outcome has the largest
    // h: work done near the root is copied into fewer branches.
    int branching = -1, branching_worst = 0, branch_candidates = 0;
    int plain = -1, plain_h = 0;
    // This step's states are freed when it ends: so is their share of the memory limit.
    struct Release {
      std::uint64_t* memory;
      std::uint64_t bytes = 0;
      ~Release() { *memory -= bytes; }
    } step_bytes{&memory_};
    // Breadth-first over helpful actions for a strictly better state.
    items.push_back({s, -1, -1, true, helpful, 0});
    seen[s.Hash()].push_back(0);
    for (std::size_t q = 0; q < items.size() && found < 0; ++q) {
      if (branching >= 0 && items[q].depth >= items[static_cast<std::size_t>(branching)].depth)
        break;
      if (!items[q].expandable) continue;
      CheckLimits();
      ++stats_.expansions;
      if (items.size() > 200000) break;  // a huge plateau: leave it to best-first search
      const std::vector<int> help = std::move(items[q].helpful);
      for (int a : help) {
        const GroundAction& act = model_.actions()[static_cast<std::size_t>(a)];
        if (plain >= 0 && !Senses(act)) continue;
        if (!eval_.Applicable(act, items[q].state)) continue;
        KState y = eval_.Apply(act, items[q].state);
        if (y.inconsistent) continue;
        const std::size_t hash = y.Hash();
        auto& bucket = seen[hash];
        bool dup = false;
        for (int id : bucket) dup = dup || items[static_cast<std::size_t>(id)].state == y;
        if (dup) {
          ++stats_.duplicates;
          continue;
        }
        const bool goal = IsGoal(y);
        const bool pending = !goal && PendingBranch(y, nullptr);
        // Enough branching candidates weighed in this layer: further sensing moves are
        // not evaluated (a wide fan-out of sensing actions, one per unknown case, would
        // otherwise cost three evaluations each at every step).
        if (pending && branch_candidates >= kMaxBranchCandidates) continue;
        if (plain >= 0 && !pending && !goal) continue;
        ++stats_.generated;
        std::vector<int> yh;
        int hy = 0;
        if (!goal) {
          ++stats_.evaluations;
          hy = heur.Evaluate(y, &yh);
        }
        bucket.push_back(static_cast<int>(items.size()));
        items.push_back({std::move(y), static_cast<int>(q), a,
                         !pending && hy < RelaxedHeuristic::kInfinity, std::move(yh),
                         items[q].depth + 1});
        memory_ += items.back().state.bytes();
        step_bytes.bytes += items.back().state.bytes();
        // A state that branches on a sensed outcome counts as progress unless it is
        // worse: branching only adds knowledge.
        if (goal) {
          found = static_cast<int>(items.size()) - 1;
          break;
        }
        // A strictly better state without a branch is taken once the rest of this
        // expansion's sensing moves are weighed: one whose hardest outcome is no worse
        // than it and that the non-branching move would make inapplicable is taken
        // instead (the case is told apart where the plan stands, not left behind and come
        // back to); the other non-branching moves are not evaluated.
        if (hy < h0 && !pending) {
          plain = static_cast<int>(items.size()) - 1;
          plain_h = hy;
          continue;
        }
        if (pending && hy <= h0) {
          ++branch_candidates;
          Move outcomes;
          PendingBranch(items.back().state, &outcomes);
          int worst = 0;
          for (const KState& c : outcomes.children) {
            ++stats_.evaluations;
            worst = std::max(worst, IsGoal(c) ? 0 : heur.Evaluate(c, nullptr));
          }
          if (branching < 0 || worst > branching_worst) {
            branching = static_cast<int>(items.size()) - 1;
            branching_worst = worst;
          }
          // Every outcome strictly better: sensing now is progress on each branch, and
          // acting first would repeat (or waste) the actions on the branches where they do
          // not help (moving towards one colour's can before knowing the colour).
          if (worst < h0 &&
              (plain < 0 ||
               (worst <= plain_h &&
                !eval_.Applicable(act, items[static_cast<std::size_t>(plain)].state)))) {
            found = branching = static_cast<int>(items.size()) - 1;
            break;
          }
        }
      }
      if (found < 0 && plain >= 0) found = plain;
    }
    if (found < 0 && branching >= 0) {
      // Only a branch makes progress over the helpful actions (the relaxation may point
      // at an action blocked by a precondition it ignores, e.g. a place that is not
      // free): before branching, any applicable action of s that is strictly better
      // without branching is taken instead.
      found = branching;
      for (std::size_t a = 0; a < model_.actions().size(); ++a) {
        const GroundAction& act = model_.actions()[a];
        if (std::find(helpful.begin(), helpful.end(), static_cast<int>(a)) != helpful.end() ||
            !eval_.Applicable(act, s))
          continue;
        KState y = eval_.Apply(act, s);
        if (y.inconsistent || y == s || PendingBranch(y, nullptr)) continue;  // y == s: a no-op
        ++stats_.generated;
        const bool goal = IsGoal(y);
        if (!goal) ++stats_.evaluations;
        if (goal || heur.Evaluate(y, nullptr) < h0) {
          memory_ += y.bytes();
          step_bytes.bytes += y.bytes();
          items.push_back({std::move(y), 0, static_cast<int>(a), false, {}, 1});
          found = static_cast<int>(items.size()) - 1;
          break;
        }
      }
    }
    if (found < 0) {
      // Stuck on this branch: complete best-first search from here (the other branches
      // keep their plans); if that fails too, the caller searches from the root.
      const long sub = graph_.SolveGraph(s, plan);
      if (sub < 0) return -1;
      attach(static_cast<std::size_t>(sub));
      return head;
    }
    std::vector<int> path;  // item indices from the first step to `found`
    for (int i = found; items[static_cast<std::size_t>(i)].parent >= 0;
         i = items[static_cast<std::size_t>(i)].parent)
      path.push_back(i);
    std::reverse(path.begin(), path.end());
    wandered = wandered || path.size() > 1;
    for (int item : path) {
      const KState& y = items[static_cast<std::size_t>(item)].state;
      const std::size_t y_hash = y.Hash();
      const auto again = std::find_if(trail.begin(), trail.end(), [&](const Visited& v) {
        return v.hash == y_hash && v.state == y;
      });
      if (again != trail.end()) {
        wandered = true;
        plan->nodes.resize(again->plan_size);
        head = again->head;
        tail = again->tail;
        trail.erase(again + 1, trail.end());
        continue;
      }
      const int a = items[static_cast<std::size_t>(item)].action;
      const GroundAction& act = model_.actions()[static_cast<std::size_t>(a)];
      const std::size_t idx = plan->nodes.size();
      plan->nodes.emplace_back();
      SetAction(act, &plan->nodes[idx]);
      attach(idx);
      trail.push_back({y, y_hash, plan->nodes.size(), head, tail});
    }
    s = std::move(items[static_cast<std::size_t>(found)].state);
  }
}

bool HillClimbing::Run(PlanResult* result) {
  PlanTree plan;
  const long root = Ehc(KState(model_.initial_state()), &plan, Heuristic(), 0);
  if (root < 0) return false;
  plan.root = static_cast<std::size_t>(root);
  result->status = PlanStatus::kSolved;
  result->plan = std::move(plan);
  return true;
}

}  // namespace kaboum::planner::internal
