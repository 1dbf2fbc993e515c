#include "kaboum/planner/search.h"

#include "kaboum/common/check.h"
#include "search_internal.h"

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
  throw InvalidArgument("unknown heuristic '" + std::string(name) +
                        "', expected one of: auto, relaxed, worlds");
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

using internal::GraphSearch;
using internal::HillClimbing;
using internal::IterativeDeepening;
using internal::SearchContext;
using internal::Stop;

PlanResult Run(const Task& task, const ExternRegistry& externs, const SearchOptions& options,
               std::stop_token stop) {
  SearchContext ctx(task, externs, options, std::move(stop));
  for (int e : ctx.model.used_externs()) {
    const std::string& name = ctx.model.domain().externs[static_cast<std::size_t>(e)].name;
    if (!externs.Contains(name))
      throw InvalidArgument("extern '" + name + "' is used by domain '" + ctx.model.domain().name +
                            "' but not registered in the ExternRegistry");
  }
  PlanResult result;
  try {
    switch (ctx.options.algorithm) {
      case SearchAlgorithm::kIterativeDeepening:
        IterativeDeepening(ctx).Run(&result);
        break;
      case SearchAlgorithm::kGreedyBestFirst: {
        GraphSearch graph(ctx);
        if (!HillClimbing(ctx, graph).Run(&result)) graph.Run(&result);
        break;
      }
      default:
        GraphSearch(ctx).Run(&result);
        break;
    }
  } catch (const Stop& s) {
    result.status = s.status;
    result.limit = s.limit;
    result.plan = {};
  }
  ctx.stats.seconds = ctx.termination.elapsed_seconds();
  ctx.stats.externs = ctx.eval.extern_stats();
  result.statistics = ctx.stats;
  return result;
}

}  // namespace

PlanResult Plan(const Task& task, const ExternRegistry& externs, const SearchOptions& options,
                std::stop_token stop) {
  if (!task.domain) throw InvalidArgument("Plan: the task has no domain");
  if (!(options.time_limit > 0)) throw InvalidArgument("SearchOptions::time_limit must be > 0");
  if (options.max_depth < 0) throw InvalidArgument("SearchOptions::max_depth must be >= 0");
  return Run(task, externs, options, std::move(stop));
}

}  // namespace kaboum::planner
