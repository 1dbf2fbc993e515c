#include "kaboum/planner/search.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <queue>
#include <unordered_map>

#include "heuristic_internal.h"
#include "kaboum/common/check.h"
#include "model_internal.h"

namespace kaboum::planner {

std::string_view ToString(SearchAlgorithm algorithm) {
  switch (algorithm) {
    case SearchAlgorithm::kBreadthFirst:
      return "bfs";
    case SearchAlgorithm::kDepthFirst:
      return "dfs";
    case SearchAlgorithm::kIterativeDeepening:
      return "ids";
    case SearchAlgorithm::kGreedyBestFirst:
      return "gbfs";
    case SearchAlgorithm::kAStar:
      return "astar";
  }
  return "?";
}

SearchAlgorithm ParseSearchAlgorithm(std::string_view name) {
  for (auto a : {SearchAlgorithm::kBreadthFirst, SearchAlgorithm::kDepthFirst,
                 SearchAlgorithm::kIterativeDeepening, SearchAlgorithm::kGreedyBestFirst,
                 SearchAlgorithm::kAStar})
    if (ToString(a) == name) return a;
  throw InvalidArgument("unknown search algorithm '" + std::string(name) +
                        "', expected one of: bfs, dfs, ids, gbfs, astar");
}

std::string_view ToString(HeuristicKind heuristic) {
  switch (heuristic) {
    case HeuristicKind::kAuto:
      return "auto";
    case HeuristicKind::kRelaxed:
      return "relaxed";
    case HeuristicKind::kWorlds:
      return "worlds";
  }
  return "?";
}

HeuristicKind ParseHeuristicKind(std::string_view name) {
  for (auto h : {HeuristicKind::kAuto, HeuristicKind::kRelaxed, HeuristicKind::kWorlds})
    if (ToString(h) == name) return h;
  throw InvalidArgument("unknown heuristic '" + std::string(name) + "', expected one of: auto, relaxed, worlds");
}

std::string_view ToString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSolved:
      return "solved";
    case PlanStatus::kUnsolvable:
      return "unsolvable";
    case PlanStatus::kLimitReached:
      return "limit reached";
    case PlanStatus::kCancelled:
      return "cancelled";
  }
  return "?";
}

std::uint64_t SearchStatistics::extern_calls() const {
  std::uint64_t n = 0;
  for (const auto& [name, s] : externs) n += s.calls + s.cache_hits;
  return n;
}

namespace {

using internal::Evaluator;
using internal::GroundAction;
using internal::KState;
using internal::kUnknown;
using internal::Model;
using internal::RelaxedHeuristic;

constexpr int kInf = std::numeric_limits<int>::max() / 4;

struct Stop {
  PlanStatus status;
  std::string limit;
};

// One way to continue from a state: an action (one child) or a branch (one child per
// outcome).
struct Move {
  int action = -1;  // ground action index, -1 for a branch
  std::string observation;
  std::vector<std::string> outcomes;
  std::vector<KState> children;
};

class Searcher {
 public:
  Searcher(const Task& task, const ExternRegistry& externs, const SearchOptions& options,
           std::stop_token stop)
      : model_(task), eval_(model_, externs), options_(options), stop_(std::move(stop)),
        start_(std::chrono::steady_clock::now()) {
    for (int e : model_.used_externs()) {
      const std::string& name = model_.domain().externs[static_cast<std::size_t>(e)].name;
      if (!externs.Contains(name))
        throw InvalidArgument("extern '" + name + "' is used by domain '" + model_.domain().name +
                              "' but not registered in the ExternRegistry");
    }
  }

  PlanResult Run() {
    PlanResult result;
    try {
      switch (options_.algorithm) {
        case SearchAlgorithm::kIterativeDeepening:
          RunIds(&result);
          break;
        case SearchAlgorithm::kGreedyBestFirst:
          if (!RunEhc(&result)) RunGraph(&result);
          break;
        default:
          RunGraph(&result);
          break;
      }
    } catch (const Stop& s) {
      result.status = s.status;
      result.limit = s.limit;
      result.plan = {};
    }
    stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    stats_.externs = eval_.extern_stats();
    result.statistics = stats_;
    return result;
  }

 private:
  void CheckLimits() {
    if (stop_.stop_requested()) throw Stop{PlanStatus::kCancelled, {}};
    if (options_.max_expansions && stats_.expansions >= options_.max_expansions)
      throw Stop{PlanStatus::kLimitReached, "expansions"};
    if ((stats_.expansions & 63) == 0 && std::isfinite(options_.time_limit)) {
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      if (t > options_.time_limit) throw Stop{PlanStatus::kLimitReached, "time"};
    }
    if (options_.max_memory_bytes && memory_ > options_.max_memory_bytes)
      throw Stop{PlanStatus::kLimitReached, "memory"};
  }

  bool IsGoal(const KState& s) { return !s.inconsistent && eval_.Holds(model_.goal(), s); }

  // A pending sensing outcome (Kw atom unknown in Kf, or Kv term without a value) as a
  // branch move; false if there is none.
  bool PendingBranch(const KState& s, Move* out) {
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
  std::vector<Move> Moves(const KState& s) {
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

  // ---------------- enforced hill-climbing (FF), per branch --------------------------
  // From s: breadth-first search over helpful actions for a state with a strictly better
  // heuristic value, commit to the path, repeat; at a pending branch recurse into every
  // outcome. Returns the plan node of s, or -1 when stuck (the caller then runs complete
  // AND/OR greedy best-first search).
  static constexpr int kMaxBranchCandidates = 8;

  long Ehc(KState s, PlanTree* plan, RelaxedHeuristic& heur, int guard) {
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
        if (branching >= 0 && items[q].depth >= items[static_cast<std::size_t>(branching)].depth) break;
        if (!items[q].expandable) continue;
        CheckLimits();
        ++stats_.expansions;
        if (items.size() > 200000) break;  // a huge plateau: leave it to best-first search
        const std::vector<int> help = std::move(items[q].helpful);
        for (int a : help) {
          const GroundAction& act = model_.actions()[static_cast<std::size_t>(a)];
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
          ++stats_.generated;
          std::vector<int> yh;
          int hy = 0;
          if (!goal) {
            ++stats_.evaluations;
            hy = heur.Evaluate(y, &yh);
          }
          bucket.push_back(static_cast<int>(items.size()));
          items.push_back({std::move(y), static_cast<int>(q), a, !pending && hy < RelaxedHeuristic::kInfinity,
                           std::move(yh), items[q].depth + 1});
          memory_ += items.back().state.bytes();
          step_bytes.bytes += items.back().state.bytes();
          // A state that branches on a sensed outcome counts as progress unless it is
          // worse: branching only adds knowledge.
          if (goal || (hy < h0 && !pending)) {
            found = static_cast<int>(items.size()) - 1;
            break;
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
            if (worst < h0) {
              found = branching = static_cast<int>(items.size()) - 1;
              break;
            }
          }
        }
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
        const long sub = SolveGraph(s, plan);
        if (sub < 0) return -1;
        attach(static_cast<std::size_t>(sub));
        return head;
      }
      std::vector<int> path;  // item indices from the first step to `found`
      for (int i = found; items[static_cast<std::size_t>(i)].parent >= 0; i = items[static_cast<std::size_t>(i)].parent)
        path.push_back(i);
      std::reverse(path.begin(), path.end());
      for (int item : path) {
        const KState& y = items[static_cast<std::size_t>(item)].state;
        const std::size_t y_hash = y.Hash();
        const auto again = std::find_if(trail.begin(), trail.end(), [&](const Visited& v) {
          return v.hash == y_hash && v.state == y;
        });
        if (again != trail.end()) {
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
        plan->nodes[idx].kind = PlanNode::Kind::kAction;
        plan->nodes[idx].action = model_.domain().actions[static_cast<std::size_t>(act.schema)].name;
        for (int o : act.args)
          plan->nodes[idx].arguments.push_back(model_.task().object(static_cast<std::size_t>(o)).name);
        attach(idx);
        trail.push_back({y, y_hash, plan->nodes.size(), head, tail});
      }
      s = std::move(items[static_cast<std::size_t>(found)].state);
    }
  }

  RelaxedHeuristic& Heuristic() {
    if (!heuristic_) heuristic_ = std::make_unique<RelaxedHeuristic>(eval_, UseWorlds());
    return *heuristic_;
  }

  bool UseWorlds() const {
    if (options_.heuristic != HeuristicKind::kAuto) return options_.heuristic == HeuristicKind::kWorlds;
    const KState& init = model_.initial_state();
    if (!init.kx.empty() || !init.clauses.empty()) return true;
    const std::function<bool(const std::vector<internal::GEffect>&)> world_conditional =
        [&](const std::vector<internal::GEffect>& effects) {
          for (const auto& e : effects)
            if (e.kind == internal::GEffect::Kind::kWhenWorld || world_conditional(e.children)) return true;
          return false;
        };
    for (const auto& a : model_.actions())
      if (world_conditional(a.effects)) return true;
    return false;
  }

  bool RunEhc(PlanResult* result) {
    PlanTree plan;
    const long root = Ehc(KState(model_.initial_state()), &plan, Heuristic(), 0);
    if (root < 0) return false;
    plan.root = static_cast<std::size_t>(root);
    result->status = PlanStatus::kSolved;
    result->plan = std::move(plan);
    return true;
  }

  // ---------------- explicit AND/OR graph engines (bfs, dfs, gbfs, astar) -------------
  struct Edge {
    int action = -1;
    std::string observation;
    std::vector<std::string> outcomes;
    std::vector<int> children;
  };
  struct Node {
    KState state;
    std::size_t hash = 0;
    int depth = 0;
    int h = 0;
    bool goal = false;
    bool expanded = false;
    bool solved = false;
    std::vector<Edge> edges;
    std::vector<std::pair<int, int>> parents;  // (node, edge)
  };
  struct OpenItem {
    long key1, key2, order;
    int node;
    bool operator>(const OpenItem& o) const {
      if (key1 != o.key1) return key1 > o.key1;
      if (key2 != o.key2) return key2 > o.key2;
      return order > o.order;
    }
  };

  int Find(const KState& s, std::size_t hash) const {
    auto it = index_.find(hash);
    if (it == index_.end()) return -1;
    for (int id : it->second)
      if (nodes_[static_cast<std::size_t>(id)].state == s) return id;
    return -1;
  }

  void MarkSolved(int id) {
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

  void RunGraph(PlanResult* result) {
    PlanTree plan;
    const long root = SolveGraph(KState(model_.initial_state()), &plan, /*top_level=*/true);
    if (root < 0) {
      result->status = PlanStatus::kUnsolvable;
      return;
    }
    plan.root = static_cast<std::size_t>(root);
    result->status = PlanStatus::kSolved;
    result->plan = std::move(plan);
  }

  // Explicit AND/OR graph search from `start`; appends the solution to `plan` and returns
  // its node index, or -1 if no plan exists from `start`. At top level a search cut by
  // max_depth throws Stop("depth"); below (from hill-climbing) it returns -1.
  long SolveGraph(KState start, PlanTree* plan, bool top_level = false) {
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
              to_push.push_back({cid, m.action >= 0 && preferred_action[static_cast<std::size_t>(m.action)]});
          }
        }
        node = &nodes_[static_cast<std::size_t>(id)];  // nodes_ may have grown
        if (edge.children.empty()) continue;           // a branch with no possible outcome
        const int e = static_cast<int>(node->edges.size());
        for (int cid : edge.children) nodes_[static_cast<std::size_t>(cid)].parents.push_back({id, e});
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
  std::size_t ExtractGraphPlan(int root, PlanTree* out) {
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
        plan.nodes[me].kind = PlanNode::Kind::kAction;
        plan.nodes[me].action = model_.domain().actions[static_cast<std::size_t>(a.schema)].name;
        for (int o : a.args) plan.nodes[me].arguments.push_back(model_.task().object(static_cast<std::size_t>(o)).name);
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

  // ---------------- iterative deepening (depth-first, transposition table) ------------
  struct TTEntry {
    int fail_bound = -1;   // no solution of height <= fail_bound
    int solved_cost = kInf;
    int move = -1;         // index into Moves() of the best move
    bool on_path = false;
    int cycle_iteration = -1;
    int cycle_fail_bound = -1;
    bool cycle_cutoff = false;
  };
  struct KStateEq {
    bool operator()(const KState& a, const KState& b) const { return a == b; }
  };

  // Height of a solution of height <= bound below s, or kInf.
  int Ids(const KState& s, int bound, bool* cutoff, bool* cycle) {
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

  void RunIds(PlanResult* result) {
    const KState& init = model_.initial_state();
    for (int bound = 0; bound <= options_.max_depth; ++bound) {
      iteration_ = bound;
      bool cutoff = false, cycle = false;
      const int r = Ids(init, bound, &cutoff, &cycle);
      if (r < kInf) {
        result->status = PlanStatus::kSolved;
        result->plan = ExtractIdsPlan();
        return;
      }
      if (!cutoff) {
        result->status = PlanStatus::kUnsolvable;
        return;
      }
    }
    throw Stop{PlanStatus::kLimitReached, "depth"};
  }

  PlanTree ExtractIdsPlan() {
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
        plan.nodes[me].kind = PlanNode::Kind::kAction;
        plan.nodes[me].action = model_.domain().actions[static_cast<std::size_t>(a.schema)].name;
        for (int o : a.args) plan.nodes[me].arguments.push_back(model_.task().object(static_cast<std::size_t>(o)).name);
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

  Model model_;
  Evaluator eval_;
  SearchOptions options_;
  std::stop_token stop_;
  std::chrono::steady_clock::time_point start_;
  SearchStatistics stats_;
  std::uint64_t memory_ = 0, graph_bytes_ = 0;
  int iteration_ = 0;
  std::unique_ptr<RelaxedHeuristic> heuristic_;
  std::deque<Node> nodes_;
  std::unordered_map<std::size_t, std::vector<int>> index_;
  std::unordered_map<KState, TTEntry, internal::KStateHash, KStateEq> tt_;
};

}  // namespace

PlanResult Plan(const Task& task, const ExternRegistry& externs, const SearchOptions& options,
                std::stop_token stop) {
  if (!task.domain) throw InvalidArgument("Plan: the task has no domain");
  if (!(options.time_limit > 0)) throw InvalidArgument("SearchOptions::time_limit must be > 0");
  if (options.max_depth < 0) throw InvalidArgument("SearchOptions::max_depth must be >= 0");
  Searcher searcher(task, externs, options, std::move(stop));
  return searcher.Run();
}

}  // namespace kaboum::planner
