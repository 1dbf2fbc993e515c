#include "kaboum/tamp/transit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/common/clock.h"

namespace kaboum::tamp {

namespace g = kaboum::geometry;
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

using Clock = SteadyClock;

// Seeds of the run's random sources: one stream per source, mixed from the user's seed.
std::uint_fast32_t MixSeed(unsigned seed, unsigned stream) {
  std::uint64_t x = (static_cast<std::uint64_t>(seed) << 32) ^ (0x9E3779B97F4A7C15ull * (stream + 1));
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 29;
  return static_cast<std::uint_fast32_t>(x & 0xFFFFFFFFu) | 1u;  // OMPL rejects seed 0
}

std::string QString(const Eigen::VectorXd& q) {
  std::string s = "[";
  char buf[32];
  for (int i = 0; i < q.size(); ++i) {
    std::snprintf(buf, sizeof(buf), "%s%.4f", i ? ", " : "", q[i]);
    s += buf;
  }
  return s + "]";
}

Eigen::VectorXd ToQ(const ob::State* state, int n) {
  const double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
  return Eigen::Map<const Eigen::VectorXd>(v, n);
}

// The largest distance of a held body's vertices from its link frame's origin (m).
double HeldExtent(const g::HeldObject& h) {
  double extent = 0;
  for (const g::ConvexPolytope& p : h.body->pieces)
    for (const Eigen::Vector3d& v : p.vertices) extent = std::max(extent, (h.X_LO * v).norm());
  return extent;
}

// A uniform sampler with its own seeded generator (instead of OMPL's process-global seed),
// counting the states it draws (the max_states budget).
class SeededSampler final : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed, long* drawn)
      : ob::RealVectorStateSampler(space), drawn_(drawn) {
    rng_.setLocalSeed(seed);
  }
  void sampleUniform(ob::State* state) override {
    ++*drawn_;
    ob::RealVectorStateSampler::sampleUniform(state);
  }

 private:
  long* drawn_;
};

class StateValidity final : public ob::StateValidityChecker {
 public:
  StateValidity(const ob::SpaceInformationPtr& si, TransitChecker* checker, int n)
      : ob::StateValidityChecker(si), checker_(checker), n_(n) {}
  bool isValid(const ob::State* state) const override {
    return si_->satisfiesBounds(state) && checker_->StateFree(ToQ(state, n_));
  }

 private:
  TransitChecker* checker_;
  int n_;
};

// Edges are certified by their bounding swept volumes, not by discrete samples.
class SweptEdgeValidator final : public ob::MotionValidator {
 public:
  SweptEdgeValidator(const ob::SpaceInformationPtr& si, TransitChecker* checker, int n)
      : ob::MotionValidator(si), checker_(checker), n_(n) {}

  bool checkMotion(const ob::State* a, const ob::State* b) const override {
    const bool ok = si_->satisfiesBounds(b) && checker_->EdgeFree(ToQ(a, n_), ToQ(b, n_));
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  // The last valid point: the edge cut into pieces of at most kPiece rad, each certified
  // by its own swept volume; the end of the last free piece is returned.
  bool checkMotion(const ob::State* a, const ob::State* b, std::pair<ob::State*, double>& last) const override {
    constexpr double kPiece = 0.1;
    const int pieces = std::max(1, static_cast<int>(std::ceil(si_->distance(a, b) / kPiece)));
    const Eigen::VectorXd qa = ToQ(a, n_), qb = ToQ(b, n_);
    Eigen::VectorXd prev = qa;
    for (int i = 1; i <= pieces; ++i) {
      const Eigen::VectorXd next = qa + (qb - qa) * (static_cast<double>(i) / pieces);
      if (!checker_->EdgeFree(prev, next)) {
        last.second = static_cast<double>(i - 1) / pieces;
        if (last.first) si_->getStateSpace()->interpolate(a, b, last.second, last.first);
        ++invalid_;
        return false;
      }
      prev = next;
    }
    ++valid_;
    return true;
  }

 private:
  TransitChecker* checker_;
  int n_;
};

class SeededRrtConnect final : public og::RRTConnect {
 public:
  SeededRrtConnect(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};

class SeededRrt final : public og::RRT {
 public:
  SeededRrt(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::RRT(si) { rng_.setLocalSeed(seed); }
};

class SeededSimplifier final : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

void QuietOmpl() {
  static std::once_flag once;
  std::call_once(once, [] { ompl::msg::setLogLevel(ompl::msg::LOG_ERROR); });
}

std::vector<Eigen::VectorXd> Waypoints(const og::PathGeometric& path, int n) {
  std::vector<Eigen::VectorXd> out;
  for (std::size_t i = 0; i < path.getStateCount(); ++i) out.push_back(ToQ(path.getState(i), n));
  return out;
}

void CheckConfiguration(const Eigen::VectorXd& q, int n, const char* what) {
  if (q.size() != n)
    throw InvalidArgument(std::string("PlanTransit: ") + what + " has " + std::to_string(q.size()) +
                          " joint values, expected " + std::to_string(n));
  if (!q.allFinite()) throw InvalidArgument(std::string("PlanTransit: ") + what + " is not finite: " + QString(q));
}

}  // namespace

TransitPlanner ParseTransitPlanner(const std::string& name) {
  if (name == "RRTConnect") return TransitPlanner::kRrtConnect;
  if (name == "RRT") return TransitPlanner::kRrt;
  throw InvalidArgument("transit planner \"" + name + "\": expected \"RRTConnect\" or \"RRT\"");
}

double JointPathLength(const std::vector<Eigen::VectorXd>& waypoints) {
  double length = 0;
  for (std::size_t i = 1; i < waypoints.size(); ++i) length += (waypoints[i] - waypoints[i - 1]).norm();
  return length;
}

TransitChecker::TransitChecker(const TransitProblem& problem) : problem_(problem) {
  if (!problem_.robot) throw InvalidArgument("TransitProblem: robot is null");
  if (!(problem_.epsilon > 0) || !std::isfinite(problem_.epsilon))
    throw InvalidArgument("TransitProblem: epsilon must be a finite number > 0 (m), got " +
                          std::to_string(problem_.epsilon));
  margin_ = problem_.margin.value_or(problem_.epsilon);
  if (!(margin_ >= 0) || !std::isfinite(margin_))
    throw InvalidArgument("TransitProblem: margin must be a finite number >= 0 (m), got " + std::to_string(margin_));
  for (std::size_t k = 0; k < problem_.obstacles.size(); ++k)
    if (!problem_.obstacles[k]) throw InvalidArgument("TransitProblem: obstacles[" + std::to_string(k) + "] is null");
  const g::RobotModel& model = problem_.robot->model();
  if (problem_.held) held_.push_back(*problem_.held);
  held_.insert(held_.end(), problem_.carried.begin(), problem_.carried.end());
  if (!problem_.held && !held_.empty()) throw InvalidArgument("TransitProblem: carried parts without a held object");
  for (const g::HeldObject& h : held_) {
    if (!h.body) throw InvalidArgument("TransitProblem: a held object or carried part has no body");
    if (h.link < 0 || h.link >= static_cast<int>(model.num_links()))
      throw InvalidArgument("TransitProblem: held object link " + std::to_string(h.link) + " is not a link of robot " +
                            model.name());
    const double extent = HeldExtent(h);
    held_extent_.push_back(extent);
  }
  for (std::size_t l = 0; l < model.num_links(); ++l)
    skip_statics_.push_back(model.dofs_moving(static_cast<int>(l)).empty());
}

bool TransitChecker::SweepFree(const std::vector<Eigen::VectorXd>& path, bool count_as_edge) {
  auto t0 = Clock::now();
  g::SweptVolumeOptions sweep_options;
  sweep_options.epsilon = problem_.epsilon;
  const g::SweptVolume sweep = g::ComputeSweptVolume(*problem_.robot, problem_.X_WB, path, sweep_options, held_);
  if (count_as_edge) {
    stats_.sweep_seconds += SecondsSince(t0);
    stats_.swept_pieces += static_cast<long>(sweep.size());
    t0 = Clock::now();
  }
  bool hit = false;
  for (const g::SweptPiece& piece : sweep.pieces) {
    // A sphere around both poses' spheres (plus the piece margin) for the broad phase.
    const Eigen::Vector3d c0 = piece.X_W0 * piece.sphere.center, c1 = piece.X_W1 * piece.sphere.center;
    const double radius = 0.5 * (c1 - c0).norm() + piece.sphere.radius + piece.margin;
    const Eigen::Vector3d center = 0.5 * (c0 + c1);
    const g::ConvexShape shape = piece.shape();
    const bool vs_statics = problem_.statics && (piece.link < 0 || !skip_statics_[piece.link]);
    if (vs_statics && problem_.statics->Collides(shape, center, radius, margin_)) hit = true;
    for (std::size_t k = 0; k < problem_.obstacles.size() && !hit; ++k)
      hit = problem_.obstacles[k]->Collides(shape, center, radius, margin_);
    if (hit) break;
  }
  stats_.collision_seconds += SecondsSince(t0);
  if (count_as_edge) {
    ++stats_.edge_checks;
    if (hit) ++stats_.edge_collisions;
  } else {
    ++stats_.state_checks;
  }
  return !hit;
}

bool TransitChecker::StateFree(const Eigen::VectorXd& q) { return SweepFree({q}, false); }

bool TransitChecker::EdgeFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b) { return SweepFree({a, b}, true); }

std::string TransitChecker::DescribeCollision(const Eigen::VectorXd& q) {
  g::SweptVolumeOptions sweep_options;
  sweep_options.epsilon = problem_.epsilon;
  const g::SweptVolume sweep = g::ComputeSweptVolume(*problem_.robot, problem_.X_WB, {q}, sweep_options, held_);
  const g::RobotModel& model = problem_.robot->model();
  for (const g::SweptPiece& piece : sweep.pieces) {
    const Eigen::Vector3d center = piece.X_W0 * piece.sphere.center;
    const std::string who = piece.link < 0 ? std::string("the held object") : "link '" + model.links()[piece.link].name + "'";
    int body = -1;
    const bool vs_statics = problem_.statics && (piece.link < 0 || !skip_statics_[piece.link]);
    const std::string within = " is within " + std::to_string(margin_) + " m of ";
    if (vs_statics && problem_.statics->Collides(piece.shape(), center, piece.sphere.radius, margin_, &body))
      return who + within + "static '" + problem_.statics->bodies()[body].name + "'";
    for (const g::BoundedScene* scene : problem_.obstacles)
      if (scene->Collides(piece.shape(), center, piece.sphere.radius, margin_, &body))
        return who + within + "'" + scene->bodies()[body].name + "'";
  }
  return {};
}

int TransitChecker::EdgeSubsteps(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  const g::RobotModel& model = problem_.robot->model();
  const double budget = problem_.epsilon / 2;
  int most = 1;
  auto count = [&](int link, double reach) {
    double revolute = 0;
    for (int d : model.dofs_moving(link))
      if (model.joints()[model.joint_of_dof(d)].type != g::JointType::kPrismatic) revolute += std::abs(b[d] - a[d]);
    if (revolute > 0 && reach > 0)
      most = std::max(most, static_cast<int>(std::ceil(revolute / std::sqrt(8 * budget / reach))));
  };
  for (int l = 0; l < static_cast<int>(model.num_links()); ++l)
    if (!problem_.robot->link_body(l).pieces.empty()) count(l, model.link_reach(l));
  for (std::size_t k = 0; k < held_.size(); ++k) count(held_[k].link, model.link_reach(held_[k].link) + held_extent_[k]);
  return most;
}

Expected<TransitPath, TransitFailure> PlanTransit(const TransitProblem& problem, const TransitOptions& options) {
  const auto t_start = Clock::now();
  if (!(options.time_limit > 0) || !std::isfinite(options.time_limit))
    throw InvalidArgument("TransitOptions: time_limit must be a finite number > 0 (s), got " +
                          std::to_string(options.time_limit));
  if (options.max_states < 1)
    throw InvalidArgument("TransitOptions: max_states must be >= 1, got " + std::to_string(options.max_states));
  if (!(options.range >= 0) || !std::isfinite(options.range))
    throw InvalidArgument("TransitOptions: range must be a finite number >= 0 (rad), got " +
                          std::to_string(options.range));
  TransitChecker checker(problem);
  const g::RobotModel& model = problem.robot->model();
  const int n = model.num_dofs();
  CheckConfiguration(problem.q_start, n, "q_start");
  CheckConfiguration(problem.q_goal, n, "q_goal");
  QuietOmpl();

  auto fail = [&](TransitFailure::Kind kind, std::string reason) {
    TransitFailure failure{kind, std::move(reason), checker.stats()};
    failure.stats.total_seconds = SecondsSince(t_start);
    return MakeUnexpected(std::move(failure));
  };

  // Joint limits: the model's, with continuous joints sampled on [-π, π] widened to the
  // two ends so both lie inside the space.
  const Eigen::VectorXd lo_limit = model.lower_limits(), hi_limit = model.upper_limits();
  Eigen::VectorXd lo = model.SamplingLower(), hi = model.SamplingUpper();
  for (const auto& [q, kind, what] :
       {std::tuple{&problem.q_start, TransitFailure::Kind::kInvalidStart, "start"},
        std::tuple{&problem.q_goal, TransitFailure::Kind::kInvalidGoal, "goal"}}) {
    for (int d = 0; d < n; ++d) {
      if ((*q)[d] < lo_limit[d] || (*q)[d] > hi_limit[d])
        return fail(kind, std::string("the ") + what + " configuration " + QString(*q) + " is outside the joint limits of " +
                              model.joints()[model.joint_of_dof(d)].name + ": [" + std::to_string(lo_limit[d]) +
                              ", " + std::to_string(hi_limit[d]) + "]");
      lo[d] = std::min(lo[d], (*q)[d]);
      hi[d] = std::max(hi[d], (*q)[d]);
    }
    if (!checker.StateFree(*q))
      return fail(kind, std::string("the ") + what + " configuration " + QString(*q) + " collides: " +
                            checker.DescribeCollision(*q));
  }
  if (checker.EdgeFree(problem.q_start, problem.q_goal)) {
    TransitPath direct{{problem.q_start, problem.q_goal}, checker.stats()};
    direct.stats.raw_waypoints = 2;
    direct.stats.total_seconds = SecondsSince(t_start);
    return direct;
  }

  auto space = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(n));
  ob::RealVectorBounds bounds(static_cast<unsigned>(n));
  for (int d = 0; d < n; ++d) {
    bounds.setLow(static_cast<unsigned>(d), lo[d]);
    bounds.setHigh(static_cast<unsigned>(d), std::max(hi[d], lo[d] + 1e-9));
  }
  space->setBounds(bounds);
  long drawn = 0;
  unsigned sampler_stream = 0;
  space->setStateSamplerAllocator([&](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, MixSeed(options.seed, 16 + sampler_stream++), &drawn);
  });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<StateValidity>(si, &checker, n));
  si->setMotionValidator(std::make_shared<SweptEdgeValidator>(si, &checker, n));
  si->setup();

  ob::ScopedState<> start(space), goal(space);
  for (int d = 0; d < n; ++d) {
    start[static_cast<unsigned>(d)] = problem.q_start[d];
    goal[static_cast<unsigned>(d)] = problem.q_goal[d];
  }
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(start, goal);

  ob::PlannerPtr planner;
  if (options.planner == TransitPlanner::kRrt) {
    auto rrt = std::make_shared<SeededRrt>(si, MixSeed(options.seed, 1));
    if (options.range > 0) rrt->setRange(options.range);
    planner = rrt;
  } else {
    auto rrt = std::make_shared<SeededRrtConnect>(si, MixSeed(options.seed, 1));
    if (options.range > 0) rrt->setRange(options.range);
    planner = rrt;
  }
  planner->setProblemDefinition(pdef);
  planner->setup();

  const auto deadline = t_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.time_limit));
  const auto t_plan = Clock::now();
  const ob::PlannerStatus status = planner->solve(ob::PlannerTerminationCondition(
      [&] { return Clock::now() >= deadline || drawn >= options.max_states; }));
  const double planning_seconds = SecondsSince(t_plan);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    const bool out_of_states = drawn >= options.max_states;
    auto failure = fail(out_of_states ? TransitFailure::Kind::kMaxStates : TransitFailure::Kind::kTimeLimit,
                        out_of_states ? "no collision-free path after " + std::to_string(drawn) +
                                            " sampled states (max_states " + std::to_string(options.max_states) + ")"
                                      : "no collision-free path within the time limit of " +
                                            std::to_string(options.time_limit) + " s (" + std::to_string(drawn) +
                                            " sampled states)");
    failure.error.stats.states_sampled = drawn;
    failure.error.stats.planning_seconds = planning_seconds;
    return failure;
  }

  auto* solution = pdef->getSolutionPath()->as<og::PathGeometric>();
  std::vector<Eigen::VectorXd> raw = Waypoints(*solution, n);
  const std::size_t raw_count = raw.size();
  std::vector<Eigen::VectorXd> result = raw;
  double simplify_seconds = 0;
  if (options.simplify && Clock::now() < deadline) {
    const auto t_simplify = Clock::now();
    og::PathGeometric path(*solution);
    SeededSimplifier simplifier(si, MixSeed(options.seed, 2));
    simplifier.simplify(path, ob::PlannerTerminationCondition([&] { return Clock::now() >= deadline; }));
    result = Waypoints(path, n);
    simplify_seconds = SecondsSince(t_simplify);
  }
  // Both ends exactly as given; every edge certified once more by its swept volume (the
  // simplifier went through the same validator; this is the returned path's certificate).
  auto certify = [&](std::vector<Eigen::VectorXd>& w) {
    if (w.size() < 2) return false;
    w.front() = problem.q_start;
    w.back() = problem.q_goal;
    for (std::size_t i = 0; i + 1 < w.size(); ++i)
      if (!checker.EdgeFree(w[i], w[i + 1])) return false;
    return true;
  };
  if (!certify(result)) {
    result = std::move(raw);
    KABOUM_DEMAND(certify(result));
  }
  TransitPath path{std::move(result), checker.stats()};
  path.stats.states_sampled = drawn;
  path.stats.planning_seconds = planning_seconds;
  path.stats.simplify_seconds = simplify_seconds;
  path.stats.raw_waypoints = raw_count;
  path.stats.total_seconds = SecondsSince(t_start);
  return path;
}

}  // namespace kaboum::tamp
