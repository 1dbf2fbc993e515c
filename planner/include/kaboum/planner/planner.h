#pragma once
/// @file
/// KABouM's knowledge-level contingent planner (paper §5), general purpose (no geometry):
///  - language.h: parse `.kab` domains/problems (docs/language.md) and contingent PDDL;
///  - externs.h: bind extern procedures, extern* cache and statistics;
///  - search.h: Plan() with bfs / dfs / ids / gbfs / astar, limits and a stop token;
///  - plan_tree.h: plan trees, JSON / DOT / text, PlanCursor for execution;
///  - validate.h: ValidatePlan() by simulation in concrete worlds;
///  - replan.h: ProgressTask() through an executed plan prefix, to replan from there.

#include "kaboum/planner/externs.h"
#include "kaboum/planner/language.h"
#include "kaboum/planner/plan_tree.h"
#include "kaboum/planner/replan.h"
#include "kaboum/planner/search.h"
#include "kaboum/planner/validate.h"
