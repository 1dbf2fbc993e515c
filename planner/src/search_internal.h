#pragma once
// The search engines behind Plan(): one SearchContext (model, evaluator, options, limits,
// statistics, heuristic) shared by the engines, and one class per engine. An engine runs
// from the initial state and writes the status and plan of a PlanResult; a limit or a stop
// request ends every engine by throwing Stop, which Plan() turns into the result's status
// (not installed).

#include <chrono>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <stop_token>
#include <string>
#include <unordered_map>
#include <vector>

#include "heuristic_internal.h"
#include "kaboum/planner/search.h"
#include "model_internal.h"
#include "termination.h"

namespace kaboum::planner::internal {

constexpr int kInf = std::numeric_limits<int>::max() / 4;

/// One way to continue from a state: an action (one child) or a branch (one child per
/// outcome).
struct Move {
  int action = -1;  // ground action index, -1 for a branch
  std::string observation;
  std::vector<std::string> outcomes;
  std::vector<KState> children;
};

/// What the engines of one Plan() call share.
struct SearchContext {
  SearchContext(const Task& task, const ExternRegistry& externs, const SearchOptions& options,
                std::stop_token stop);

  Model model;
  Evaluator eval;
  SearchOptions options;
  TerminationCondition termination;
  SearchStatistics stats;
  std::uint64_t memory = 0;  // bytes of states the engines hold
  std::unique_ptr<RelaxedHeuristic> heuristic;
};

/// An engine: successor moves, goal test and limits over a shared SearchContext.
class SearchEngine {
 public:
  explicit SearchEngine(SearchContext& c);
  SearchEngine(const SearchEngine&) = delete;
  SearchEngine& operator=(const SearchEngine&) = delete;
  virtual ~SearchEngine() = default;

  /// Searches from the initial state and sets `result`'s status and plan; false if the
  /// engine gives up without an answer (another engine may then run).
  virtual bool Run(PlanResult* result) = 0;

 protected:
  /// Throws Stop when the termination condition is reached (a stop request, or a limit on
  /// expansions, time or memory).
  void CheckLimits();
  bool IsGoal(const KState& s);
  /// A pending sensing outcome (Kw atom unknown in Kf, or Kv term without a value) as a
  /// branch move; false if there is none.
  bool PendingBranch(const KState& s, Move* out);
  /// The moves from a (non-goal) state: a branch if sensing is pending, else the actions.
  std::vector<Move> Moves(const KState& s);
  RelaxedHeuristic& Heuristic();
  /// Makes `node` the plan node of ground action `a` (schema name and object names).
  void SetAction(const GroundAction& a, PlanNode* node) const;
  bool UseWorlds() const;
  /// Whether `a` senses (a Kw or Kv effect of its own, not under a condition).
  static bool Senses(const GroundAction& a);

  const Model& model_;
  Evaluator& eval_;
  const SearchOptions& options_;
  const TerminationCondition& termination_;
  SearchStatistics& stats_;
  std::uint64_t& memory_;
  std::unique_ptr<RelaxedHeuristic>& heuristic_;
};

/// Explicit AND/OR graph search (breadth-first, depth-first, greedy best-first, weighted
/// A*, after options.algorithm).
class GraphSearch : public SearchEngine {
 public:
  using SearchEngine::SearchEngine;
  bool Run(PlanResult* result) override;
  /// Explicit AND/OR graph search from `start`; appends the solution to `plan` and returns
  /// its node index, or -1 if no plan exists from `start`. At top level a search cut by
  /// max_depth throws Stop("depth"); below (from hill-climbing) it returns -1.
  long SolveGraph(KState start, PlanTree* plan, bool top_level = false);

 private:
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

  int Find(const KState& s, std::size_t hash) const;
  void MarkSolved(int id);
  std::size_t ExtractGraphPlan(int root, PlanTree* out);

  std::uint64_t graph_bytes_ = 0;
  std::deque<Node> nodes_;
  std::unordered_map<std::size_t, std::vector<int>> index_;
};

/// Enforced hill-climbing (FF), per branch. From s: breadth-first search over helpful
/// actions for a state with a strictly better heuristic value, commit to the path, repeat;
/// at a pending branch recurse into every outcome. Run() is false when stuck (the caller
/// then runs complete AND/OR greedy best-first search with the same graph engine).
class HillClimbing : public SearchEngine {
 public:
  HillClimbing(SearchContext& c, GraphSearch& graph) : SearchEngine(c), graph_(graph) {}
  bool Run(PlanResult* result) override;

 private:
  static constexpr int kMaxBranchCandidates = 8;
  /// The states a segment's shortening search generates at most.
  static constexpr std::size_t kMaxShortenStates = 512;
  /// The plan node of s, or -1 when stuck.
  long Ehc(KState s, PlanTree* plan, RelaxedHeuristic& heur, int guard);

  GraphSearch& graph_;
};

/// Iterative deepening (depth-first, transposition table).
class IterativeDeepening : public SearchEngine {
 public:
  using SearchEngine::SearchEngine;
  bool Run(PlanResult* result) override;

 private:
  struct TTEntry {
    int fail_bound = -1;  // no solution of height <= fail_bound
    int solved_cost = kInf;
    int move = -1;  // index into Moves() of the best move
    bool on_path = false;
    int cycle_iteration = -1;
    int cycle_fail_bound = -1;
    bool cycle_cutoff = false;
  };
  struct KStateEq {
    bool operator()(const KState& a, const KState& b) const { return a == b; }
  };

  /// Height of a solution of height <= bound below s, or kInf.
  int Ids(const KState& s, int bound, bool* cutoff, bool* cycle);
  PlanTree ExtractIdsPlan();

  int iteration_ = 0;
  std::unordered_map<KState, TTEntry, KStateHash, KStateEq> tt_;
};

}  // namespace kaboum::planner::internal
