// Motion generation over a World (motions.h): grasps by IK, Cartesian lines, the pick /
// place / transfer / present motions, transits, handovers and assemblies.
#include "kaboum/tamp/motions.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/ik.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/path.h"
#include "kaboum/tamp/motion_check.h"
#include "kaboum/tamp/world.h"
#include "world_internal.h"

namespace kaboum::tamp {

namespace g = kaboum::geometry;
using internal::Clock;
using internal::Count;
using internal::GraspSolution;
using internal::TablesOf;

namespace {

constexpr double kIkPositionTolerance = 1e-5;     // m
constexpr double kIkOrientationTolerance = 1e-4;  // rad
constexpr double kCartesianStep = 0.02;           // m between Cartesian line samples
constexpr double kCartesianJointJump = 0.2;       // rad: larger means an IK branch switch

Pose Lifted(const Pose& X, double h) {
  Pose L = X;
  L.translation().z() += h;
  return L;
}

// How far a grasp attempt got: a failure at a later stage says more about what to change.
int Progress(MotionStage stage) {
  switch (stage) {
    case MotionStage::kGrasp:
      return 1;
    case MotionStage::kPreGrasp:
      return 2;
    case MotionStage::kLift:
      return 3;
    default:
      return 0;
  }
}

// Marks the segments of `m` not yet labelled as `stage`.
void Label(Motion& m, MotionStage stage) { m.stages.resize(m.held.size(), stage); }

std::string Metres(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.3f", v);
  return b;
}

// A failure of a later stage of the same pose (a place reuses the grasp's IK: its
// "grasp" is the placement, its "pre-grasp" line the retreat).
MotionFailure Restage(MotionFailure f, MotionStage grasp_as, MotionStage pre_grasp_as) {
  if (f.stage == MotionStage::kGrasp)
    f.stage = grasp_as;
  else if (f.stage == MotionStage::kPreGrasp)
    f.stage = pre_grasp_as;
  return f;
}

// A failure of the place motion an insertion is made of: its placement (IK at the
// inserted pose, the descent) is the insertion's.
MotionFailure AsInsertion(MotionFailure f) {
  if (f.stage == MotionStage::kPlace || f.stage == MotionStage::kGrasp)
    f.stage = MotionStage::kAssemble;
  return f;
}

void AppendTransit(const World& world, Motion& m, const Eigen::VectorXd& to,
                   const std::optional<Held>& held);
void CountPath(const World& world, Clock::time_point t0);

}  // namespace

namespace internal {

MotionFailure Failure(MotionStage stage, MotionFailure::Kind kind, std::string robot,
                      std::string object, std::string message) {
  MotionFailure f;
  f.stage = stage;
  f.kind = kind;
  f.robot = std::move(robot);
  f.object = std::move(object);
  f.message = std::move(message);
  return f;
}

}  // namespace internal

using internal::Failure;

namespace {

std::optional<Eigen::VectorXd> SolveIkWorld(const WorldModel& wm, int r, const Pose& X_WT,
                                            const Eigen::VectorXd& seed, int restarts,
                                            unsigned seed_value) {
  g::IkOptions ik;
  ik.position_tolerance = kIkPositionTolerance;
  ik.orientation_tolerance = kIkOrientationTolerance;
  ik.max_restarts = restarts;
  ik.seed = seed_value;
  const g::IkResult result =
      g::SolveIk(wm.robot(r), wm.robot_data(r).X_WB.inverse() * X_WT, seed, ik);
  if (!result.success) return std::nullopt;
  return result.q;
}

MotionFailure ReachFailure(const WorldModel& wm, int r, const std::string& type, const Pose& X_WT,
                           MotionStage stage, const std::string& what) {
  MotionFailure f;
  f.stage = stage;
  f.robot = wm.scene().robots[r].name;
  f.object = type;
  const g::RobotModel& model = wm.robot(r);
  g::IkOptions ik;
  ik.position_tolerance = kIkPositionTolerance;
  ik.orientation_tolerance = kIkOrientationTolerance;
  ik.max_restarts = std::min(wm.scene().sampling.ik_restarts, 4);
  ik.seed = wm.scene().sampling.seed;
  ik.position_only = true;
  const Pose X_BT = wm.robot_data(r).X_WB.inverse() * X_WT;
  const g::IkResult position = g::SolveIk(model, X_BT, wm.robot_data(r).home, ik);
  g::IkResult best = position;
  if (position.success) {
    ik.position_only = false;
    best = g::SolveIk(model, X_BT, wm.robot_data(r).home, ik);
  }
  // A tool-chain joint the best attempt pushed against its limit is what blocks it.
  const Eigen::VectorXd& lo = model.lower_limits();
  const Eigen::VectorXd& hi = model.upper_limits();
  for (int d : model.tool_chain_dofs()) {
    if (best.q[d] > lo[d] + 1e-6 && best.q[d] < hi[d] - 1e-6) continue;
    for (std::size_t j = 0; j < model.joints().size(); ++j)
      if (model.dof_of_joint(static_cast<int>(j)) == d) f.joint = model.joints()[j].name;
    break;
  }
  f.distance_m = position.success ? 0.0 : position.position_error;
  f.kind = !f.joint.empty() ? MotionFailure::Kind::kJointLimit : MotionFailure::Kind::kUnreachable;
  f.message = "robot " + f.robot + " cannot " + what + ": ";
  if (!position.success)
    f.message += "the tool pose is " + Metres(position.position_error) + " m beyond the workspace";
  else
    f.message += "the tool position is within reach but not in this orientation";
  if (!f.joint.empty()) f.message += " (joint " + f.joint + " at its limit)";
  return f;
}

std::optional<std::vector<Eigen::VectorXd>> CartesianLine(const WorldModel& wm, int r,
                                                          const Pose& A, const Pose& B,
                                                          const Eigen::VectorXd& q_A,
                                                          long* ik_calls, std::string* why) {
  // Straight tool line A → B with the orientation of A held fixed, IK seeded by the
  // previous sample; a joint jump means IK switched branch, so the line is rejected.
  g::CartesianPathOptions line;
  line.max_translation_step = kCartesianStep;
  line.orientation = g::OrientationMode::kConstant;
  line.max_joint_jump = kCartesianJointJump;
  line.ik.position_tolerance = kIkPositionTolerance;
  line.ik.orientation_tolerance = kIkOrientationTolerance;
  Pose X_BB = wm.robot_data(r).X_WB.inverse() * B;
  X_BB.linear() = (wm.robot_data(r).X_WB.inverse() * A).linear();
  const g::CartesianPathResult result = g::PlanCartesianPath(wm.robot(r), q_A, X_BB, line);
  *ik_calls += static_cast<long>(std::max<std::size_t>(result.path.size(), 1));
  if (!result.success) {
    if (why)
      *why = result.failure + " (" +
             Metres(result.fraction * (B.translation() - A.translation()).norm()) + " of " +
             Metres((B.translation() - A.translation()).norm()) + " m done)";
    return std::nullopt;
  }
  return result.path;
}

}  // namespace

namespace internal {

Expected<GraspSolution, MotionFailure> SolveGrasp(const World& world, int r,
                                                  const std::string& type, const Pose& X_WO) {
  const WorldModel& wm = world.model();
  QuantisedKey key;
  key.AddInt(r).Add(type).Add(X_WO);
  {
    std::lock_guard lock(TablesOf(world).mutex);
    if (auto it = TablesOf(world).grasp.find(key); it != TablesOf(world).grasp.end()) {
      Count(world, &GeometryStats::grasp_cache_hits, 1);
      return it->second;
    }
  }
  const auto t0 = Clock::now();
  long calls = 0;
  // The restarts' seed is a function of the key, so the cached answer does not depend on
  // which of the (within 1e-9 equal) queries came first; the IK targets are X_WO's.
  const unsigned seed = wm.scene().sampling.seed ^ static_cast<unsigned>(key.Hash());
  std::optional<GraspSolution> found;
  // The attempt that got furthest: its stage, the pose it could not reach, what it tried
  // and why the line stopped (empty for an IK failure at a pose).
  struct Attempt {
    MotionStage stage = MotionStage::kUnknown;
    Pose X_WT = Pose::Identity();
    std::string what, line_failure;
  } furthest;
  auto failed = [&](MotionStage stage, const Pose& X, std::string what, std::string line_failure) {
    if (Progress(stage) > Progress(furthest.stage))
      furthest = {stage, X, std::move(what), std::move(line_failure)};
  };
  const std::string lift_text =
      "lift by " + Metres(wm.scene().sampling.lift_height) + " m (sampling.lift_height)";
  for (const auto& grasp : wm.scene().robots[r].grasps) {
    if (grasp.object_type != type || found) continue;
    for (int k = 0; k < grasp.yaw_samples && !found; ++k) {
      const Pose X_OT =
          Pose(Eigen::AngleAxisd(2.0 * M_PI * k / grasp.yaw_samples, Eigen::Vector3d::UnitZ())) *
          grasp.X_OT;
      const Pose X_WT = X_WO * X_OT;
      ++calls;
      const auto q_grasp = SolveIkWorld(wm, r, X_WT, wm.robot_data(r).home,
                                        wm.scene().sampling.ik_restarts, seed + k);
      if (!q_grasp) {
        failed(MotionStage::kGrasp, X_WT, "reach the grasp of " + type, "");
        continue;
      }
      // Retreat line grasp → pre-grasp, then up to the transit height; the approach is its
      // reverse, so the joint-interpolated transit only ever joins lifted poses.
      const Pose X_pre = X_WT * Eigen::Translation3d(grasp.approach);
      std::string why;
      auto back = CartesianLine(wm, r, X_WT, X_pre, *q_grasp, &calls, &why);
      if (!back) {
        failed(MotionStage::kPreGrasp, X_pre,
               "follow the approach line to the pre-grasp of " + type, why);
        continue;
      }
      auto up = CartesianLine(wm, r, X_pre, Lifted(X_pre, wm.scene().sampling.lift_height),
                              back->back(), &calls, &why);
      if (!up) {
        failed(MotionStage::kLift, Lifted(X_pre, wm.scene().sampling.lift_height),
               lift_text + " above the pre-grasp of " + type, why);
        continue;
      }
      back->insert(back->end(), up->begin() + 1, up->end());
      auto lift = CartesianLine(wm, r, X_WT, Lifted(X_WT, wm.scene().sampling.lift_height),
                                *q_grasp, &calls, &why);
      if (!lift) {
        failed(MotionStage::kLift, Lifted(X_WT, wm.scene().sampling.lift_height),
               lift_text + " from the grasp of " + type, why);
        continue;
      }
      std::reverse(back->begin(), back->end());
      found = GraspSolution{std::move(*back), std::move(*lift), X_OT.inverse()};
    }
  }
  Expected<GraspSolution, MotionFailure> result = MakeUnexpected(MotionFailure{});
  if (found) {
    result = std::move(*found);
  } else if (furthest.stage == MotionStage::kUnknown) {
    MotionFailure f;
    f.stage = MotionStage::kGrasp;
    f.kind = MotionFailure::Kind::kNotDefined;
    f.robot = wm.scene().robots[r].name;
    f.object = type;
    f.message = "robot " + f.robot + " has no grasp of object type " + type +
                " (add one under its \"grasps\")";
    result = MakeUnexpected(std::move(f));
  } else {
    MotionFailure f = ReachFailure(wm, r, type, furthest.X_WT, furthest.stage, furthest.what);
    if (!furthest.line_failure.empty()) {
      f.message += "; the line stops: " + furthest.line_failure;
      if (furthest.line_failure.find("joint jump") != std::string::npos &&
          f.kind != MotionFailure::Kind::kJointLimit)
        f.kind = MotionFailure::Kind::kJointJump;
    }
    result = MakeUnexpected(std::move(f));
  }
  std::lock_guard lock(TablesOf(world).mutex);
  Count(world, &GeometryStats::ik_calls, calls);
  Count(world, &GeometryStats::ik_seconds, SecondsSince(t0));
  TablesOf(world).grasp.insert_or_assign(key, result);
  return result;
}

}  // namespace internal

using internal::SolveGrasp;

namespace {

// From home, a transit to the grasp's pre-grasp pose, then its approach to the grasp,
// nothing held.
Motion Approaching(const World& world, int r, const GraspSolution& grasp) {
  Motion m;
  m.robot = r;
  m.waypoints = {world.model().home(r)};
  AppendTransit(world, m, grasp.approach.front(), std::nullopt);
  Label(m, MotionStage::kTransit);
  m.waypoints.insert(m.waypoints.end(), grasp.approach.begin() + 1, grasp.approach.end());
  m.held.resize(m.waypoints.size() - 1, std::nullopt);
  Label(m, MotionStage::kPreGrasp);
  return m;
}

}  // namespace

MotionResult PickMotion(const World& world, int r, const std::string& type, const Pose& X_WO) {
  const WorldModel& wm = world.model();
  const auto t0 = Clock::now();
  const auto grasp = SolveGrasp(world, r, type, X_WO);
  if (!grasp) return MakeUnexpected(grasp.error());
  Motion m = Approaching(world, r, *grasp);
  const Held held{type, grasp->X_TO};
  const std::size_t off_support = m.held.size();  // grasp → first lift sample
  for (std::size_t i = 1; i < grasp->lift.size(); ++i) {
    m.waypoints.push_back(grasp->lift[i]);
    m.held.push_back(held);
  }
  Label(m, MotionStage::kLift);
  AppendTransit(world, m, wm.home(r), held);
  Label(m, MotionStage::kTransit);
  m.support.assign(m.held.size(), false);
  m.support[off_support] = true;
  CountPath(world, t0);
  return m;
}

MotionResult GraspMotion(const World& world, int r, const std::string& type, const Pose& X_WO) {
  const auto t0 = Clock::now();
  const auto grasp = SolveGrasp(world, r, type, X_WO);
  if (!grasp) return MakeUnexpected(grasp.error());
  Motion m = Approaching(world, r, *grasp);
  m.support.assign(m.held.size(), false);
  CountPath(world, t0);
  return m;
}

namespace {

Motion Presenting(const World& world, int r, const std::string& type, const GraspSolution& grasp,
                  MotionStage lowering) {
  const WorldModel& wm = world.model();
  Motion m;
  m.robot = r;
  const Held held{type, grasp.X_TO};
  m.waypoints = {wm.home(r)};
  AppendTransit(world, m, grasp.lift.back(), held);
  Label(m, MotionStage::kTransit);
  for (auto it = grasp.lift.rbegin() + 1; it != grasp.lift.rend(); ++it) {
    m.waypoints.push_back(*it);
    m.held.push_back(held);
  }
  Label(m, lowering);
  m.support.assign(m.held.size(), false);
  return m;
}

void CountPath(const World& world, Clock::time_point t0) {
  std::lock_guard lock(TablesOf(world).mutex);
  Count(world, &GeometryStats::path_calls, 1);
  Count(world, &GeometryStats::path_seconds, SecondsSince(t0));
}

}  // namespace

MotionResult PresentMotion(const World& world, int r, const std::string& type, const Pose& X_WO) {
  const auto t0 = Clock::now();
  const auto grasp = SolveGrasp(world, r, type, X_WO);
  if (!grasp)
    return MakeUnexpected(Restage(grasp.error(), MotionStage::kPresent, MotionStage::kPresent));
  Motion m = Presenting(world, r, type, *grasp, MotionStage::kPresent);
  CountPath(world, t0);
  return m;
}

MotionResult PlaceMotion(const World& world, int r, const std::string& type, const Pose& X_WO) {
  const WorldModel& wm = world.model();
  const auto t0 = Clock::now();
  const auto grasp = SolveGrasp(world, r, type, X_WO);
  if (!grasp)
    return MakeUnexpected(Restage(grasp.error(), MotionStage::kPlace, MotionStage::kRetreat));
  // Present the object at X_WO, then release it and retreat home.
  Motion m = Presenting(world, r, type, *grasp, MotionStage::kPlace);
  const std::size_t onto_support = m.held.size() - 1;  // the last lowering sample → placed
  for (auto it = grasp->approach.rbegin() + 1; it != grasp->approach.rend(); ++it) {
    m.waypoints.push_back(*it);
    m.held.push_back(std::nullopt);
  }
  Label(m, MotionStage::kRetreat);
  AppendTransit(world, m, wm.home(r), std::nullopt);
  Label(m, MotionStage::kTransit);
  m.support.assign(m.held.size(), false);
  m.support[onto_support] = true;
  CountPath(world, t0);
  return m;
}

MotionResult TransferMotion(const World& world, int r, const std::string& type, const Pose& X_from,
                            const Pose& X_to, TransferMode mode) {
  const WorldModel& wm = world.model();
  const auto t0 = Clock::now();
  const auto grasp = SolveGrasp(world, r, type, X_from);
  if (!grasp) return MakeUnexpected(grasp.error());
  const Pose X_WT_from = X_from * grasp->X_TO.inverse();
  // The tool keeps its orientation; the object lands at X_to's position (upright).
  Pose X_WT_to = X_WT_from;
  X_WT_to.translation() += X_to.translation() - X_from.translation();
  const double h = wm.scene().sampling.lift_height;
  long calls = 0;
  const Held held{type, grasp->X_TO};
  MotionResult result = MakeUnexpected(MotionFailure{});
  // Down to the destination and the retreat after release are Cartesian lines in both
  // modes; kUpright also crosses at lift height on a Cartesian line.
  const Eigen::VectorXd& q_lifted = grasp->lift.back();
  std::optional<std::vector<Eigen::VectorXd>> across, down;
  std::string why;
  if (mode == TransferMode::kJoint) {
    ++calls;
    const auto above = SolveIkWorld(wm, r, Lifted(X_WT_to, h), q_lifted,
                                    wm.scene().sampling.ik_restarts, wm.scene().sampling.seed);
    if (above) across = std::vector<Eigen::VectorXd>{q_lifted, *above};
  } else {
    across = CartesianLine(wm, r, Lifted(X_WT_from, h), Lifted(X_WT_to, h), q_lifted, &calls, &why);
  }
  if (across)
    down = CartesianLine(wm, r, Lifted(X_WT_to, h), X_WT_to, across->back(), &calls, &why);
  std::optional<std::vector<Eigen::VectorXd>> retreat;
  const GraspSpec* spec = nullptr;
  for (const auto& gs : wm.scene().robots[r].grasps)
    if (gs.object_type == type) spec = &gs;
  if (down && spec)
    retreat = CartesianLine(wm, r, X_WT_to, X_WT_to * Eigen::Translation3d(spec->approach),
                            down->back(), &calls, &why);
  if (retreat) {
    Motion m;
    m.robot = r;
    auto add = [&](const std::vector<Eigen::VectorXd>& qs, bool holding, MotionStage stage) {
      for (std::size_t i = 1; i < qs.size(); ++i) {
        m.waypoints.push_back(qs[i]);
        m.held.push_back(holding ? std::optional<Held>(held) : std::nullopt);
        m.support.push_back(false);
      }
      Label(m, stage);
    };
    m.waypoints.push_back(grasp->lift.front());
    add(grasp->lift, true, MotionStage::kLift);
    if (mode == TransferMode::kJoint) {
      AppendTransit(world, m, across->back(), held);
      Label(m, MotionStage::kTransfer);
    } else {
      add(*across, true, MotionStage::kTransfer);
    }
    add(*down, true, MotionStage::kPlace);
    add(*retreat, false, MotionStage::kRetreat);
    AppendTransit(world, m, wm.home(r), std::nullopt);
    Label(m, MotionStage::kTransit);
    m.support.resize(m.held.size(), false);
    // Only the first lift segment and the last lowering segment touch the support.
    m.support.front() = true;
    for (std::size_t i = m.held.size(); i-- > 0;) {
      if (m.held[i]) {
        m.support[i] = true;
        break;
      }
    }
    result = std::move(m);
  } else if (!across) {
    MotionFailure f = ReachFailure(wm, r, type, Lifted(X_WT_to, h), MotionStage::kTransfer,
                                   "carry " + type + " across at lift height to the destination");
    if (!why.empty()) f.message += "; the line stops: " + why;
    result = MakeUnexpected(std::move(f));
  } else if (!down) {
    MotionFailure f = ReachFailure(wm, r, type, X_WT_to, MotionStage::kPlace,
                                   "lower " + type + " onto the destination");
    f.message += "; the line stops: " + why;
    result = MakeUnexpected(std::move(f));
  } else {
    MotionFailure f =
        ReachFailure(wm, r, type, spec ? X_WT_to * Eigen::Translation3d(spec->approach) : X_WT_to,
                     MotionStage::kRetreat, "retreat from " + type + " at the destination");
    if (!why.empty()) f.message += "; the line stops: " + why;
    result = MakeUnexpected(std::move(f));
  }
  std::lock_guard lock(TablesOf(world).mutex);
  Count(world, &GeometryStats::ik_calls, calls);
  Count(world, &GeometryStats::path_calls, 1);
  Count(world, &GeometryStats::path_seconds, SecondsSince(t0));
  return result;
}

Expected<Motion, TransitFailure> PlanTransitMotion(const World& world, const TransitQuery& query) {
  const WorldModel& wm = world.model();
  return PlanTransitMotion(world, query, wm.transit_options());
}

Expected<Motion, TransitFailure> PlanTransitMotion(const World& world, const TransitQuery& query,
                                                   const TransitOptions& options) {
  const WorldModel& wm = world.model();
  const int r = query.robot;
  TransitProblem problem = wm.MakeTransitProblem(r, query.q_start, query.q_goal, query.held);
  QuantisedKey key;
  key.AddInt(r).Add(query.q_start).Add(query.q_goal);
  AddHeld(key, query.held);
  if (!query.carried.empty() && !query.held)
    throw InvalidArgument("PlanTransitMotion: carried parts need a held object");
  key.AddInt(static_cast<std::int64_t>(query.carried.size()));
  for (const Held& part : query.carried) {
    if (!wm.scene().object_types.count(part.object_type))
      throw InvalidArgument("PlanTransitMotion: unknown object type \"" + part.object_type + "\"");
    AddHeld(key, part);
    problem.carried.push_back(
        {wm.robot(r).tool_link(), &wm.type_body(part.object_type), part.X_TO});
  }
  key.AddInt(static_cast<std::int64_t>(query.objects.size()));
  for (const PlacedObject& o : query.objects) {
    if (!wm.scene().object_types.count(o.type))
      throw InvalidArgument("PlanTransitMotion: unknown object type \"" + o.type + "\"");
    key.Add(o.type).Add(o.X_WO);
  }
  key.AddInt(static_cast<std::int64_t>(query.others.size()));
  for (const RobotAt& o : query.others) {
    if (o.robot < 0 || o.robot >= wm.num_robots() || o.robot == r)
      throw InvalidArgument("PlanTransitMotion: other robot " + std::to_string(o.robot) +
                            " is not another robot of the scene");
    if (o.q.size() != wm.robot(o.robot).num_dofs())
      throw InvalidArgument("PlanTransitMotion: other robot " + std::to_string(o.robot) +
                            " configuration has " + std::to_string(o.q.size()) +
                            " values, expected " + std::to_string(wm.robot(o.robot).num_dofs()));
    key.AddInt(o.robot).Add(o.q);
    AddHeld(key, o.held);
  }
  key.AddInt(static_cast<int>(options.planner)).Add(options.time_limit).AddInt(options.max_states);
  key.AddInt(options.seed).AddInt(options.simplify ? 1 : 0).Add(options.range);
  {
    std::lock_guard lock(TablesOf(world).mutex);
    if (auto it = TablesOf(world).transit.find(key); it != TablesOf(world).transit.end()) {
      Count(world, &GeometryStats::transit_cache_hits, 1);
      return *it->second;
    }
  }

  // Obstacles: the listed objects, and the other robots where the query puts them (at
  // home when no robot is listed: the World's own scene of them).
  std::vector<g::BoundedScene::Body> objects;
  for (std::size_t i = 0; i < query.objects.size(); ++i)
    objects.push_back({"object " + std::to_string(i) + " (" + query.objects[i].type + ")",
                       wm.type_body(query.objects[i].type), query.objects[i].X_WO});
  const g::BoundedScene objects_scene(std::move(objects));
  std::optional<g::BoundedScene> others_scene;
  if (!query.others.empty()) {
    std::vector<g::BoundedScene::Body> others;
    for (int o = 0; o < wm.num_robots(); ++o) {
      if (o == r) continue;
      Eigen::VectorXd q = wm.home(o);
      std::optional<Held> held;
      for (const RobotAt& at : query.others)
        if (at.robot == o) {
          q = at.q;
          held = at.held;
        }
      const g::RobotModel& model = wm.robot(o);
      const std::vector<Pose> poses = wm.LinkPoses(o, q);
      for (std::size_t l = 0; l < model.num_links(); ++l)
        if (!model.links()[l].convex.empty())
          others.push_back({wm.scene().robots[o].name + "/" + model.links()[l].name,
                            wm.robot_data(o).bounded->link_body(static_cast<int>(l)), poses[l]});
      if (held)
        others.push_back({wm.scene().robots[o].name + " holding " + held->object_type,
                          wm.type_body(held->object_type), poses[model.tool_link()] * held->X_TO});
    }
    others_scene.emplace(std::move(others));
    problem.obstacles.clear();
    if (others_scene->num_pieces() > 0) problem.obstacles.push_back(&*others_scene);
  }
  if (objects_scene.num_pieces() > 0) problem.obstacles.push_back(&objects_scene);

  // Seeded from the query, so the answer does not depend on the order of calls.
  TransitOptions seeded = options;
  seeded.seed = options.seed ^ static_cast<unsigned>(key.Hash());
  const auto planned = PlanTransit(problem, seeded);
  std::shared_ptr<const Expected<Motion, TransitFailure>> result;
  if (planned) {
    Motion m;
    m.robot = r;
    m.waypoints = planned->waypoints;
    m.held.assign(m.waypoints.size() - 1, query.held);
    m.support.assign(m.held.size(), false);
    result = std::make_shared<const Expected<Motion, TransitFailure>>(std::move(m));
  } else {
    result =
        std::make_shared<const Expected<Motion, TransitFailure>>(MakeUnexpected(planned.error()));
  }
  std::lock_guard lock(TablesOf(world).mutex);
  Count(world, &GeometryStats::transit_plans, 1);
  TablesOf(world).transit[key] = result;
  return *result;
}

namespace {

void AppendTransit(const World& world, Motion& m, const Eigen::VectorXd& to,
                   const std::optional<Held>& held) {
  const WorldModel& wm = world.model();
  KABOUM_DEMAND(!m.waypoints.empty());
  std::vector<Eigen::VectorXd> path{m.waypoints.back(), to};
  if (wm.scene().sampling.transit == SamplingSpec::Transit::kSampling && m.waypoints.back() != to) {
    const TransitQuery query{
        .robot = m.robot, .q_start = m.waypoints.back(), .q_goal = to, .held = held};
    // No path (e.g. the goal itself collides): keep the direct segment; the motion's
    // predicates then report the collision as they would without sampling.
    if (const auto planned = PlanTransitMotion(world, query)) path = planned->waypoints;
  }
  for (std::size_t i = 1; i < path.size(); ++i) {
    m.waypoints.push_back(path[i]);
    m.held.push_back(held);
    m.support.push_back(false);
  }
}

}  // namespace

Expected<HandoverMotions, MotionFailure> PlanHandover(const World& world, int giver,
                                                      const std::string& type, int taker) {
  const WorldModel& wm = world.model();
  KABOUM_DEMAND(giver != taker);
  Pose X = Pose::Identity();
  X.translation() =
      0.5 * (wm.robot_data(giver).X_WB.translation() + wm.robot_data(taker).X_WB.translation());
  X.translation().z() += wm.scene().sampling.handover_height;
  std::string last;
  // The last candidate's structured reason, when a motion could not be made (a collision
  // is only named: explaining each candidate's would cost more than the search).
  std::optional<MotionFailure> last_failure;
  const auto failed = [&](const MotionFailure& f) {
    last = Describe(f);
    last_failure = f;
  };
  const auto collides = [&](const char* what) {
    last = what;
    last_failure.reset();
  };
  for (int k = 0; k < wm.scene().sampling.handover_samples; ++k) {
    X.linear() = Eigen::AngleAxisd(2.0 * M_PI * k / wm.scene().sampling.handover_samples,
                                   Eigen::Vector3d::UnitZ())
                     .toRotationMatrix();
    auto present = PresentMotion(world, giver, type, X);
    if (!present) {
      failed(present.error());
      continue;
    }
    if (MotionCollides(world, *present, MotionCheckRequest::Environment())) {
      collides("the giver's presentation collides");
      continue;
    }
    auto take = PickMotion(world, taker, type, X);
    const auto approach = GraspMotion(world, taker, type, X);
    if (!take || !approach) {
      failed(!take ? take.error() : approach.error());
      continue;
    }
    if (MotionCollides(world, *take, MotionCheckRequest::Environment()) ||
        MotionCollides(
            world, *approach,
            MotionCheckRequest::RobotAt(giver, present->waypoints.back(), std::nullopt))) {
      collides("the taker's grasp collides with the environment or the giver");
      continue;
    }
    auto release = GraspMotion(world, giver, type, X);
    if (!release) {
      failed(release.error());
      continue;
    }
    if (MotionCollides(world, *release, MotionCheckRequest::Environment()) ||
        MotionCollides(
            world, *release,
            MotionCheckRequest::RobotAt(taker, approach->waypoints.back(), std::nullopt))) {
      collides("the giver's release collides with the environment or the taker");
      continue;
    }
    std::reverse(release->waypoints.begin(), release->waypoints.end());
    std::reverse(release->stages.begin(), release->stages.end());
    return HandoverMotions{X, std::move(*present), std::move(*take), std::move(*release)};
  }
  MotionFailure f =
      Failure(MotionStage::kHandover, MotionFailure::Kind::kNoCandidate,
              wm.scene().robots[giver].name, type,
              "no handover pose of " + type + " from " + wm.scene().robots[giver].name + " to " +
                  wm.scene().robots[taker].name + " among " +
                  std::to_string(wm.scene().sampling.handover_samples) +
                  " (sampling.handover_samples, handover_height); last: " + last);
  if (last_failure) {
    // What the last candidate ran into: which robot, how far beyond its workspace, which
    // joint at its limit.
    f.robot = last_failure->robot;
    f.distance_m = last_failure->distance_m;
    f.joint = last_failure->joint;
    f.link = last_failure->link;
    f.body = last_failure->body;
    f.waypoint = last_failure->waypoint;
  }
  return MakeUnexpected(std::move(f));
}

Expected<BimanualMotions, MotionFailure> PlanBimanualAssembly(const World& world, int holder,
                                                              const std::string& parent_type,
                                                              int inserter,
                                                              const std::string& child_type) {
  const WorldModel& wm = world.model();
  KABOUM_DEMAND(holder != inserter);
  const AssemblySpec* spec = wm.scene().FindAssembly(parent_type, child_type);
  if (!spec || spec->site.empty())
    return MakeUnexpected(Failure(MotionStage::kAssemble, MotionFailure::Kind::kNotDefined,
                                  wm.scene().robots[holder].name, child_type,
                                  "the scene has no assembly of " + child_type + " into " +
                                      parent_type +
                                      " with a \"site\" (add one under /assemblies)"));
  const Pose X_site = wm.scene().FindLocation(spec->site)->X_WL;
  auto present = PresentMotion(world, holder, parent_type, X_site);
  if (!present) return MakeUnexpected(present.error());
  if (MotionCollides(world, *present, MotionCheckRequest::Environment()))
    return MakeUnexpected(
        CollisionFailure(world, *present, "the holder's presentation of " + parent_type));
  auto insert = PlaceMotion(world, inserter, child_type, X_site * spec->X_PC);
  if (!insert) return MakeUnexpected(AsInsertion(insert.error()));
  if (MotionCollides(world, *insert, MotionCheckRequest::Environment()))
    return MakeUnexpected(CollisionFailure(world, *insert, "the insertion of " + child_type));
  if (MotionCollides(
          world, *insert,
          MotionCheckRequest::RobotAt(holder, present->waypoints.back(), present->held.back())))
    return MakeUnexpected(Failure(MotionStage::kAssemble, MotionFailure::Kind::kCollision,
                                  wm.scene().robots[inserter].name, child_type,
                                  "the insertion of " + child_type + " collides with robot " +
                                      wm.scene().robots[holder].name + " holding " + parent_type));
  return BimanualMotions{X_site, std::move(*present), std::move(*insert)};
}

MotionResult AssembleMotion(const World& world, int r, const std::string& child_type,
                            const std::string& parent_type, const Pose& X_parent) {
  const WorldModel& wm = world.model();
  const AssemblySpec* spec = wm.scene().FindAssembly(parent_type, child_type);
  if (!spec)
    return MakeUnexpected(Failure(MotionStage::kAssemble, MotionFailure::Kind::kNotDefined,
                                  wm.scene().robots[r].name, child_type,
                                  "the scene has no assembly of " + child_type + " into " +
                                      parent_type + " (add one under /assemblies)"));
  auto m = PlaceMotion(world, r, child_type, X_parent * spec->X_PC);
  if (!m) return MakeUnexpected(AsInsertion(m.error()));
  if (MotionCollides(world, *m, MotionCheckRequest::Environment()))
    return MakeUnexpected(CollisionFailure(world, *m, "the insertion of " + child_type));
  if (MotionCollides(world, *m, MotionCheckRequest::ObjectLinks(parent_type, X_parent))) {
    MotionFailure f = CollisionFailure(world, *m, "the insertion of " + child_type,
                                       {{parent_type, {parent_type, X_parent}}});
    f.stage = MotionStage::kAssemble;
    return MakeUnexpected(std::move(f));
  }
  return m;
}

}  // namespace kaboum::tamp
