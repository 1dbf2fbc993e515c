# kaboum_planner: the knowledge-level (PKS-style) contingent planner. General purpose:
# it must not include geometry headers (checked by .ci/check_deps.sh).
kaboum_add_library(kaboum_planner ALIAS kaboum::planner
  SOURCES
    # Languages: the .kab and PDDL front ends, and the Contingent-FF plan writer.
    src/lexer.cc src/kab_parser.cc src/pddl_parser.cc src/cff_writer.cc
    src/externs.cc
    # Ground model and knowledge states.
    src/model.cc src/grounding.cc src/knowledge.cc src/evaluator.cc src/effects.cc
    # Search: Plan(), the shared engine state and limits, one file per engine, the heuristic.
    src/search.cc src/search_engine.cc src/termination.cc src/graph_search.cc
    src/hill_climbing.cc src/iterative_deepening.cc src/heuristic.cc
    # Plans: trees, goal checks, validation and replanning.
    src/plan_tree.cc src/goal_check.cc src/validate.cc src/replan.cc
  DEPS_PUBLIC kaboum::common
  DEPS_PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
