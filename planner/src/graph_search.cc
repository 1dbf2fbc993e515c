// Explicit AND/OR graph search: breadth-first, depth-first, greedy best-first and weighted A*
// over the knowledge states, with duplicate detection; the best solution extracted from it.

#include <algorithm>
#include <deque>
#include <functional>
#include <queue>
#include <unordered_map>

#include "kaboum/common/check.h"
#include "search_internal.h"

namespace kaboum::planner::internal {

int GraphSearch::Find(const KState& s, std::size_t hash) const {
  auto it = index_.find(hash);
  if (it == index_.end()) return -1;
  for (int id : it->second)
    if (nodes_[static_cast<std::size_t>(id)].state == s) return id;
  return -1;
}

void GraphSearch::MarkSolved(int id) {
  std::vector<int> work{id};
  while (!work.empty()) {
    const int n = work.back();
    work.pop_back();
    auto& node = nodes_[static_cast<std::size_t>(n)];
    if (node.solved) continue;
    node.solved = true;
    for (const auto& [p, e] : node.parents) {
      if (nodes_[static_cast<std::size_t>(p)].solved) continue;
      const Edge& edge = nodes_[static_cast<std::size_t>(p)].edges[static_cast<std::size_t>(e)];
      bool all = true;
      for (int c : edge.children) all = all && nodes_[static_cast<std::size_t>(c)].solved;
      if (all) work.push_back(p);
    }
  }
}

bool GraphSearch::Run(PlanResult* result) {
  PlanTree plan;
  const long root = SolveGraph(KState(model_.initial_state()), &plan, /*top_level=*/true);
  if (root < 0) {
    result->status = PlanStatus::kUnsolvable;
    return true;
  }
  plan.root = static_cast<std::size_t>(root);
  result->status = PlanStatus::kSolved;
  result->plan = std::move(plan);
  return true;
}

long GraphSearch::SolveGraph(KState start, PlanTree* plan, bool top_level) {
  nodes_.clear();
  index_.clear();
  memory_ -= graph_bytes_;
  graph_bytes_ = 0;
  const bool heuristic = options_.algorithm == SearchAlgorithm::kGreedyBestFirst ||
                         options_.algorithm == SearchAlgorithm::kAStar;
  if (options_.algorithm == SearchAlgorithm::kAStar && !(options_.astar_weight >= 1.0))
    throw InvalidArgument("SearchOptions::astar_weight must be >= 1, got " +
                          std::to_string(options_.astar_weight));
  RelaxedHeuristic* h = heuristic ? &Heuristic() : nullptr;
  std::deque<int> fifo;
  std::vector<int> lifo;
  std::priority_queue<OpenItem, std::vector<OpenItem>, std::greater<>> pq;
  long order = 0;
  std::vector<int> helpful;
  std::vector<char> preferred_action(model_.actions().size(), 0);
  bool depth_cut = false;

  const auto push = [&](int id, bool preferred) {
    auto& node = nodes_[static_cast<std::size_t>(id)];
    switch (options_.algorithm) {
      case SearchAlgorithm::kBreadthFirst:
        fifo.push_back(id);
        break;
      case SearchAlgorithm::kDepthFirst:
        lifo.push_back(id);
        break;
      case SearchAlgorithm::kGreedyBestFirst:
        // After enforced hill-climbing failed: best-first on g + 2h (weighted A*, with
        // helpful successors first among ties). Pure h ordering wanders into deep
        // sensing subtrees of contingent tasks; the depth term keeps it complete and fast.
        pq.push({node.depth + 2L * node.h, preferred ? 0 : 1, order++, id});
        break;
      default: {
        const long f = node.depth + static_cast<long>(options_.astar_weight * node.h);
        pq.push({f, node.h, order++, id});
        break;
      }
    }
  };
  // Creates (or finds) the node of `s`; returns its id and whether it is new.
  const auto get = [&](KState&& s, int depth, bool* fresh) {
    const std::size_t hash = s.Hash();
    if (const int id = Find(s, hash); id >= 0) {
      *fresh = false;
      ++stats_.duplicates;
      return id;
    }
    *fresh = true;
    const int id = static_cast<int>(nodes_.size());
    memory_ += s.bytes() + sizeof(Node);
    graph_bytes_ += s.bytes() + sizeof(Node);
    nodes_.push_back(Node{});
    Node& node = nodes_.back();
    node.state = std::move(s);
    node.hash = hash;
    node.depth = depth;
    index_[hash].push_back(id);
    ++stats_.generated;
    stats_.stored_states = nodes_.size();
    node.goal = IsGoal(node.state);
    if (heuristic && !node.goal) {
      ++stats_.evaluations;
      node.h = h->Evaluate(node.state, nullptr);
    }
    return id;
  };

  bool fresh = false;
  const int root = get(std::move(start), 0, &fresh);
  if (nodes_[0].goal) MarkSolved(root);
  if (!nodes_[0].goal && nodes_[0].h < RelaxedHeuristic::kInfinity) push(root, true);
  while (!nodes_[static_cast<std::size_t>(root)].solved) {
    int id = -1;
    if (!fifo.empty()) {
      id = fifo.front();
      fifo.pop_front();
    } else if (!lifo.empty()) {
      id = lifo.back();
      lifo.pop_back();
    } else if (!pq.empty()) {
      id = pq.top().node;
      pq.pop();
    } else {
      break;
    }
    Node* node = &nodes_[static_cast<std::size_t>(id)];
    if (node->expanded || node->solved) continue;
    if (node->depth >= options_.max_depth) {
      depth_cut = true;
      continue;
    }
    CheckLimits();
    ++stats_.expansions;
    node->expanded = true;
    if (heuristic && options_.algorithm == SearchAlgorithm::kGreedyBestFirst) {
      h->Evaluate(node->state, &helpful);
      for (int a : helpful) preferred_action[static_cast<std::size_t>(a)] = 1;
    }
    std::vector<Move> moves = Moves(node->state);
    const int depth = node->depth;
    std::vector<std::pair<int, bool>> to_push;
    for (auto& m : moves) {
      Edge edge;
      edge.action = m.action;
      edge.observation = std::move(m.observation);
      edge.outcomes = std::move(m.outcomes);
      // Branching is not an action: its children stay at the same depth.
      const int child_depth = m.action >= 0 ? depth + 1 : depth;
      for (auto& c : m.children) {
        bool is_new = false;
        const int cid = get(std::move(c), child_depth, &is_new);
        edge.children.push_back(cid);
        if (is_new) {
          const Node& cn = nodes_[static_cast<std::size_t>(cid)];
          if (!cn.goal && cn.h < RelaxedHeuristic::kInfinity)
            to_push.push_back(
                {cid, m.action >= 0 && preferred_action[static_cast<std::size_t>(m.action)]});
        }
      }
      node = &nodes_[static_cast<std::size_t>(id)];  // nodes_ may have grown
      if (edge.children.empty()) continue;           // a branch with no possible outcome
      const int e = static_cast<int>(node->edges.size());
      for (int cid : edge.children)
        nodes_[static_cast<std::size_t>(cid)].parents.push_back({id, e});
      node->edges.push_back(std::move(edge));
    }
    if (heuristic && options_.algorithm == SearchAlgorithm::kGreedyBestFirst)
      for (int a : helpful) preferred_action[static_cast<std::size_t>(a)] = 0;
    // Solved children (goals, or states solved earlier) may solve this node now.
    for (std::size_t e = 0; e < nodes_[static_cast<std::size_t>(id)].edges.size(); ++e) {
      bool all = true;
      for (int c : nodes_[static_cast<std::size_t>(id)].edges[e].children)
        all = all && nodes_[static_cast<std::size_t>(c)].solved;
      if (all) {
        MarkSolved(id);
        break;
      }
    }
    for (const auto& c : nodes_[static_cast<std::size_t>(id)].edges)
      for (int cid : c.children)
        if (nodes_[static_cast<std::size_t>(cid)].goal) MarkSolved(cid);
    if (options_.algorithm == SearchAlgorithm::kDepthFirst)
      std::reverse(to_push.begin(), to_push.end());
    for (const auto& [cid, pref] : to_push) push(cid, pref);
  }
  if (!nodes_[static_cast<std::size_t>(root)].solved) {
    if (depth_cut && top_level) throw Stop{PlanStatus::kLimitReached, "depth"};
    return -1;
  }
  return static_cast<long>(ExtractGraphPlan(root, plan));
}

// Appends the best solution below `root` to `plan`; returns the index of its first node.
std::size_t GraphSearch::ExtractGraphPlan(int root, PlanTree* out) {
  // Height of the best solution below each solved node (Bellman-Ford style fixpoint).
  std::vector<int> cost(nodes_.size(), kInf), best(nodes_.size(), -1);
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (nodes_[i].goal) cost[i] = 0;
  bool changed = true;
  while (changed) {
    changed = false;
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      const Node& n = nodes_[i];
      if (!n.solved || n.goal) continue;
      for (std::size_t e = 0; e < n.edges.size(); ++e) {
        const Edge& edge = n.edges[e];
        int c = 0;
        for (int ch : edge.children) c = std::max(c, cost[static_cast<std::size_t>(ch)]);
        if (c >= kInf) continue;
        if (edge.action >= 0) c += 1;
        if (c < cost[i]) {
          cost[i] = c;
          best[i] = static_cast<int>(e);
          changed = true;
        }
      }
    }
  }
  KABOUM_DEMAND(cost[static_cast<std::size_t>(root)] < kInf);
  PlanTree& plan = *out;
  std::unordered_map<int, std::size_t> made;
  std::function<std::size_t(int)> build = [&](int id) -> std::size_t {
    if (auto it = made.find(id); it != made.end()) return it->second;
    const Node& n = nodes_[static_cast<std::size_t>(id)];
    const std::size_t me = plan.nodes.size();
    plan.nodes.emplace_back();
    made[id] = me;
    if (n.goal) {
      plan.nodes[me].kind = PlanNode::Kind::kGoal;
      return me;
    }
    const Edge& edge = n.edges[static_cast<std::size_t>(best[static_cast<std::size_t>(id)])];
    if (edge.action >= 0) {
      const GroundAction& a = model_.actions()[static_cast<std::size_t>(edge.action)];
      SetAction(a, &plan.nodes[me]);
      const std::size_t next = build(edge.children[0]);
      plan.nodes[me].next = next;
    } else {
      plan.nodes[me].kind = PlanNode::Kind::kBranch;
      plan.nodes[me].observation = edge.observation;
      for (std::size_t k = 0; k < edge.children.size(); ++k) {
        const std::size_t child = build(edge.children[k]);
        plan.nodes[me].branches.push_back({edge.outcomes[k], child});
      }
    }
    return me;
  };
  return build(root);
}

}  // namespace kaboum::planner::internal
