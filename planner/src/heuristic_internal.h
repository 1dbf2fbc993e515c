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

namespace kaboum::planner::internal {

class RelaxedHeuristic {
 public:
  static constexpr int kInfinity = std::numeric_limits<int>::max() / 4;

  explicit RelaxedHeuristic(Evaluator& eval);
  /// Heuristic value (kInfinity: dead end, only when the relaxation is a sound
  /// over-approximation). `helpful` receives relaxed-plan actions applicable now.
  int Evaluate(const KState& s, std::vector<int>* helpful);
  bool prunes_dead_ends() const { return sound_; }

 private:
  struct RAction {
    std::vector<int> pre, add, del;
    std::vector<int> sense;  // atoms sensed (Kw): both polarities, if unknown in the state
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
  std::vector<std::vector<int>> pre_of_;      // fact -> actions having it as precondition
  std::vector<std::vector<int>> achievers_;   // fact -> actions adding it
  std::vector<int> no_pre_actions_;
  std::vector<int> goal_facts_;
  bool sound_ = true;
  std::unordered_map<const GFormula*, ExternOptions> extern_options_;
  std::vector<char> disabled_;  // actions whose memoised extern precondition never holds
  // Workspace.
  std::vector<int> cost_, supporter_, remaining_, sum_;
  std::vector<char> in_state_;
};

}  // namespace kaboum::planner::internal
