#pragma once
// Delete-relaxation heuristic over Kf (not installed): facts are "known true", "known
// false" and "function = value"; sensing adds both outcomes (optimistic); conditional
// effects are treated as unconditional and preconditions other than literal ones are
// ignored (optimistic). The estimate is the size of an hadd-supported relaxed plan (hFF)
// plus, for each goal literal that holds now but that the relaxed plan deletes, the cost
// of restoring it (1 + unmet preconditions of its cheapest achiever): that term sees the
// "a goal that is true now must be undone" structure delete relaxation misses.

#include <cstdint>
#include <limits>
#include <map>
#include <unordered_map>
#include <vector>

#include "model_internal.h"

// Worlds mode (what the search uses for tasks with Kx groups, clauses or world-conditional
// effects) sees through uncertainty: a world picks one open member of every Kx group and
// unit-propagates the clauses; in it, a world-conditional effect fires only when its
// condition holds in the world (or is known or made known), sensing an atom the world
// decides reveals the world's value only, and a goal literal the world makes true costs
// nothing. The estimate is the number of distinct actions in the union of the worlds'
// relaxed plans: the cost of a plan that works in all of them without knowing which one
// holds (conformant achievement: dunk every package), while sensing one case away removes
// that world (the branch that knows it needs only its own actions). Worlds are chosen to
// cover every open member of the widest group (world j takes its member j; another group
// takes the member at the same slot of its whole group as that member has in the widest
// one's, or the next open one, so sensing one case away leaves the other worlds
// unchanged), at most kMaxWorlds of them; worlds where the goal holds already are skipped,
// and of the others at most kMaxPlannedWorlds, spread evenly, get a relaxed plan, their union
// scaled to all.

namespace kaboum::planner::internal {

class RelaxedHeuristic {
 public:
  static constexpr int kInfinity = std::numeric_limits<int>::max() / 4;

  static constexpr int kMaxWorlds = 256;
  static constexpr int kMaxPlannedWorlds = 16;

  /// `worlds`: the worlds mode above; otherwise the plain Kf relaxation. `memory`, when
  /// given, is the search's count of bytes held: the estimate cache adds its size there
  /// (and takes it back when it restarts or the heuristic is destroyed), so the search's
  /// memory limit covers it.
  explicit RelaxedHeuristic(Evaluator& eval, bool worlds = false, std::uint64_t* memory = nullptr);
  ~RelaxedHeuristic();
  RelaxedHeuristic(const RelaxedHeuristic&) = delete;
  RelaxedHeuristic& operator=(const RelaxedHeuristic&) = delete;
  /// Heuristic value (kInfinity: dead end, only when the relaxation is a sound
  /// over-approximation). `helpful` receives relaxed-plan actions applicable now.
  int Evaluate(const KState& s, std::vector<int>* helpful);
  bool prunes_dead_ends() const { return sound_; }

 private:
  struct RAction {
    std::vector<int> pre, add, del;
    std::vector<int> sense;    // atoms sensed (Kw): both polarities, if unknown in the state
    int owner = -1;            // the ground action (a world-conditional effect's own action)
    std::vector<int> touches;  // a world-conditional effect's atoms (world variant only)
    // Worlds mode, while building: the action's world-conditional effects.
    std::vector<const GEffect*> conditional;
  };
  // Worlds mode: the fact "literal holds in the world" of a condition literal.
  int WorldFact(int atom, bool positive);
  // Sets world_value_ for world `j` of `s`; false if that world contradicts the clauses.
  bool MakeWorld(const KState& s, const std::vector<std::vector<int>>& open, int j);
  // The goal with its literals read in the current world (true there or known).
  bool GoalHoldsInWorld(const GFormula& f, const KState& s);
  // One relaxed plan in the current world (or the state itself): its relaxed actions in
  // `plan`, the extra restore costs in `*extra`; false if the goal is unreachable.
  // `rebuild_rules`: the state's Kx / clause rules are built anew (else those of the last
  // call on the same state and mode are reused).
  bool RelaxedPlan(const KState& s, bool in_world, bool rebuild_rules, std::vector<int>* plan,
                   int* extra, std::vector<int>* helpful);
  struct Rule {
    std::vector<int> pre;
    int add;
    int remaining;
    int sum;
  };
  int Fact(int atom, bool positive) const { return positive ? atom : num_atoms_ + atom; }
  int PairFact(int fterm, int value);
  int FormulaCost(const GFormula& f, const KState& s);
  void MarkFormula(const GFormula& f, const KState& s, std::vector<int>* marked);
  // A memoised extern query K(extern*(args)) whose arguments are constants or function
  // terms holds for some assignments of those terms: `options` lists, per true
  // assignment, its function-value facts (empty option: always true; no option: never).
  struct ExternOptions {
    bool optimistic = true;  // not analysable (plain extern, other argument forms, too many)
    std::vector<std::vector<int>> options;
  };
  const ExternOptions& OptionsOf(const GFormula& f);
  int OptionCost(const std::vector<int>& option) const;
  void AddEffects(const std::vector<GEffect>& effects, RAction* a);

  Evaluator* eval_;
  const Model* model_;
  int num_atoms_ = 0;
  std::map<std::pair<int, int>, int> pair_index_;
  std::vector<std::vector<int>> pairs_of_fterm_;
  int num_facts_ = 0;
  std::vector<RAction> actions_;
  std::vector<std::vector<int>> pre_of_;     // fact -> actions having it as precondition
  std::vector<std::vector<int>> achievers_;  // fact -> actions adding it
  std::vector<int> no_pre_actions_;
  std::vector<int> goal_facts_;
  bool sound_ = true;
  std::unordered_map<const GFormula*, ExternOptions> extern_options_;
  std::vector<char> disabled_;  // actions whose memoised extern precondition never holds
  bool worlds_ = false;
  bool goal_in_world_ = false;            // goal literals true in the current world cost nothing
  std::vector<int> world_fact_;           // [2 * atoms]: K fact -> its world fact, or -1
  std::vector<int> world_known_;          // the K facts that have a world fact, in creation order
  std::vector<int> world_atom_;           // world fact -> literal (atom * 2 + negated)
  std::vector<int> known_of_world_fact_;  // [facts]: world fact -> its K fact, else -1
  // Workspace.
  std::vector<int> cost_, supporter_, remaining_, sum_;
  std::vector<char> in_state_;
  std::vector<char> kx_member_;           // per atom: in a Kx group of the evaluated state
  std::vector<signed char> world_value_;  // per atom in the current world: -1 open, 0, 1
  std::vector<int> owner_seen_;
  std::vector<Rule> rules_;
  std::unordered_map<int, std::vector<int>> rules_of_;
  std::vector<char> fact_done_, in_plan_, deleted_;
  std::vector<std::pair<int, int>> queue_;
  std::vector<int> candidates_;
  int stamp_ = 0;
  // Estimates of the states evaluated so far (the search re-evaluates equal states: the
  // same sensed outcome reached from different steps), up to kCacheBytes, then restarted;
  // its bytes count in the search's memory (memory_).
  struct Cached {
    int h;
    std::vector<int> helpful;
  };
  static constexpr std::size_t kCacheBytes = std::size_t{64} << 20;
  std::unordered_map<KState, Cached, KStateHash> cache_;
  std::size_t cache_bytes_ = 0;
  std::uint64_t* memory_ = nullptr;
  int Compute(const KState& s, std::vector<int>* helpful);
};

}  // namespace kaboum::planner::internal
