#include "kaboum/tamp/world.h"

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <functional>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"

namespace kaboum::tamp {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double ShapeRadius(const Shape& s) {
  switch (s.kind) {
    case Shape::Kind::kBox: return 0.5 * s.size.norm();
    case Shape::Kind::kCylinder: return std::hypot(s.radius, 0.5 * s.length);
    case Shape::Kind::kSphere: return s.radius;
  }
  return 0;
}

std::string QKey(const Eigen::VectorXd& q) {
  std::string k;
  char buf[32];
  for (int i = 0; i < q.size(); ++i) {
    std::snprintf(buf, sizeof(buf), "%.6f,", q[i]);
    k += buf;
  }
  return k;
}

Pose Lifted(const Pose& X, double h) {
  Pose L = X;
  L.translation().z() += h;
  return L;
}

}  // namespace

std::string PoseKey(const Pose& X) {
  std::string k;
  char buf[40];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 4; ++j) {
      std::snprintf(buf, sizeof(buf), "%.6f,", X.matrix()(i, j));
      k += buf;
    }
  }
  return k;
}

World::World(Scene scene, WorldOptions options)
    : scene_(std::move(scene)), options_(options) {
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < scene_.robots.size(); ++i) {
    const RobotSpec& spec = scene_.robots[i];
    const std::string at = "/robots/" + std::to_string(i);
    try {
      robots_.push_back(ChainRobot::LoadUrdf(spec.urdf, spec.tool_link));
    } catch (const Error& e) {
      throw InvalidArgument(scene_.source.string() + ": error: " + at + "/urdf: " + e.what());
    }
    for (const auto& [joint, limits] : spec.limits) {
      try {
        robots_.back().RestrictLimits(joint, limits.first, limits.second);
      } catch (const InvalidArgument& e) {
        throw InvalidArgument(scene_.source.string() + ": error: " + at + "/limits/" + joint + ": " + e.what());
      }
    }
    const ChainRobot& robot = robots_.back();
    Eigen::VectorXd q = Eigen::VectorXd::Zero(robot.num_dofs());
    if (!spec.home.empty()) {
      if (static_cast<int>(spec.home.size()) != robot.num_dofs())
        throw InvalidArgument(scene_.source.string() + ": error: " + at + "/home: expected " +
                              std::to_string(robot.num_dofs()) + " joint values, got " +
                              std::to_string(spec.home.size()));
      for (int d = 0; d < robot.num_dofs(); ++d) q[d] = spec.home[d];
    }
    const Eigen::VectorXd lo = robot.lower(), hi = robot.upper();
    for (int d = 0; d < robot.num_dofs(); ++d) {
      if (q[d] < lo[d] || q[d] > hi[d])
        throw InvalidArgument(scene_.source.string() + ": error: " + at + "/home/" +
                              std::to_string(d) + ": " + std::to_string(q[d]) +
                              " is outside the joint limits [" + std::to_string(lo[d]) + ", " +
                              std::to_string(hi[d]) + "]");
    }
    homes_.push_back(q);
  }
  for (const auto& s : scene_.statics) static_bodies_.push_back(BoundingBody(s.shape, s.X_WS));
  for (int r = 0; r < num_robots(); ++r) {
    std::vector<ConvexBody> bodies;
    for (const auto& [shape, X] : RobotShapes(r, homes_[r], false)) {
      ConvexBody b = BoundingBody(shape, X);
      b.radius += scene_.epsilon;
      b.UpdateBounds();
      bodies.push_back(b);
    }
    robot_home_bodies_.push_back(std::move(bodies));
  }
  // Every location must be reachable by some robot with some grasp of some object type.
  for (std::size_t i = 0; i < scene_.locations.size(); ++i) {
    bool reachable = false;
    for (int r = 0; r < num_robots() && !reachable; ++r) {
      for (const auto& g : scene_.robots[r].grasps) {
        if (SolveGrasp(r, g.object_type, scene_.locations[i].X_WL)) {
          reachable = true;
          break;
        }
      }
    }
    if (!reachable)
      throw InvalidArgument(scene_.source.string() + ": error: /locations/" + std::to_string(i) +
                            ": location \"" + scene_.locations[i].name +
                            "\" is unreachable by every robot (no grasp of any object type "
                            "has an IK solution there)");
  }
  stats_.preprocessing_seconds = Since(t0);
}

int World::FindRobot(const std::string& name) const {
  for (int i = 0; i < num_robots(); ++i)
    if (scene_.robots[i].name == name) return i;
  return -1;
}

GeometryStats World::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void World::ResetStats() const {
  std::lock_guard lock(mutex_);
  const double pre = stats_.preprocessing_seconds;
  stats_ = {};
  stats_.preprocessing_seconds = pre;
}

std::vector<std::pair<Shape, Pose>> World::RobotShapes(int r, const Eigen::VectorXd& q,
                                                       bool skip_root) const {
  const ChainRobot& robot = robots_[r];
  const std::vector<Pose> poses = robot.LinkPoses(scene_.robots[r].X_WB, q);
  std::vector<std::pair<Shape, Pose>> out;
  if (!skip_root)
    for (const auto& g : robot.root_geometry()) out.emplace_back(g.shape, poses[0] * g.X_LG);
  for (std::size_t j = 0; j < robot.joints().size(); ++j) {
    // Links before the first moving joint are rigidly attached to the root.
    bool rigid_with_root = true;
    for (std::size_t k = 0; k <= j; ++k) rigid_with_root = rigid_with_root && robot.joints()[k].dof < 0;
    if (skip_root && rigid_with_root) continue;
    for (const auto& g : robot.joints()[j].child_geometry)
      out.emplace_back(g.shape, poses[j + 1] * g.X_LG);
  }
  return out;
}

std::optional<World::GraspSolution> World::SolveGrasp(int r, const std::string& type,
                                                      const Pose& X_WO) const {
  const std::string key = std::to_string(r) + "|" + type + "|" + PoseKey(X_WO);
  {
    std::lock_guard lock(mutex_);
    if (auto it = grasp_cache_.find(key); it != grasp_cache_.end()) return it->second;
  }
  const auto t0 = Clock::now();
  long calls = 0;
  std::mt19937 rng(scene_.sampling.seed ^ static_cast<unsigned>(std::hash<std::string>{}(key)));
  const ChainRobot& robot = robots_[r];
  const Pose& X_WB = scene_.robots[r].X_WB;
  std::optional<GraspSolution> found;
  for (const auto& g : scene_.robots[r].grasps) {
    if (g.object_type != type || found) continue;
    for (int k = 0; k < g.yaw_samples && !found; ++k) {
      const Pose X_OT =
          Pose(Eigen::AngleAxisd(2.0 * M_PI * k / g.yaw_samples, Eigen::Vector3d::UnitZ())) * g.X_OT;
      const Pose X_WT = X_WO * X_OT;
      ++calls;
      const IkResult grasp = robot.SolveIk(X_WB, X_WT, homes_[r], scene_.sampling.ik_restarts, rng);
      if (!grasp.found) continue;
      // Retreat line grasp → pre-grasp, then up to the transit height; the approach is its
      // reverse, so the joint-interpolated transit only ever joins lifted poses.
      const Pose X_pre = X_WT * Eigen::Translation3d(g.approach);
      auto back = CartesianLine(r, X_WT, X_pre, grasp.q, &calls);
      if (!back) continue;
      auto up = CartesianLine(r, X_pre, Lifted(X_pre, scene_.sampling.lift_height), back->back(), &calls);
      if (!up) continue;
      back->insert(back->end(), up->begin() + 1, up->end());
      auto lift = CartesianLine(r, X_WT, Lifted(X_WT, scene_.sampling.lift_height), grasp.q, &calls);
      if (!lift) continue;
      std::reverse(back->begin(), back->end());
      found = GraspSolution{std::move(*back), std::move(*lift), X_OT.inverse()};
    }
  }
  std::lock_guard lock(mutex_);
  stats_.ik_calls += calls;
  stats_.ik_seconds += Since(t0);
  grasp_cache_[key] = found;
  return found;
}

std::optional<std::vector<Eigen::VectorXd>> World::CartesianLine(int r, const Pose& A,
                                                                 const Pose& B,
                                                                 const Eigen::VectorXd& q_A,
                                                                 long* ik_calls) const {
  // Dense IK along the straight line A → B (fixed orientation of A), seeded by the previous
  // sample; a joint jump means IK switched branch, so the line is rejected.
  std::mt19937 rng(scene_.sampling.seed);
  std::vector<Eigen::VectorXd> out = {q_A};
  const double length = (B.translation() - A.translation()).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(length / 0.02)));
  for (int s = 1; s <= steps; ++s) {
    Pose X = A;
    X.translation() = A.translation() + (B.translation() - A.translation()) * (double(s) / steps);
    ++*ik_calls;
    const IkResult ik = robots_[r].SolveIk(scene_.robots[r].X_WB, X, out.back(), 0, rng);
    if (!ik.found || (ik.q - out.back()).cwiseAbs().maxCoeff() > 0.2) return std::nullopt;
    out.push_back(ik.q);
  }
  return out;
}

std::optional<Motion> World::PickMotion(int r, const std::string& type, const Pose& X_WO) const {
  const auto t0 = Clock::now();
  const auto g = SolveGrasp(r, type, X_WO);
  if (!g) return std::nullopt;
  Motion m;
  m.robot = r;
  const Held held{type, g->X_TO};
  m.waypoints = {homes_[r]};
  for (const auto& q : g->approach) {
    m.waypoints.push_back(q);
    m.held.push_back(std::nullopt);
  }
  for (std::size_t i = 1; i < g->lift.size(); ++i) {
    m.waypoints.push_back(g->lift[i]);
    m.held.push_back(held);
  }
  m.waypoints.push_back(homes_[r]);
  m.held.push_back(held);
  m.support.assign(m.held.size(), false);
  m.support[g->approach.size()] = true;
  std::lock_guard lock(mutex_);
  ++stats_.path_calls;
  stats_.path_seconds += Since(t0);
  return m;
}

std::optional<Motion> World::GraspMotion(int r, const std::string& type, const Pose& X_WO) const {
  const auto t0 = Clock::now();
  const auto g = SolveGrasp(r, type, X_WO);
  if (!g) return std::nullopt;
  Motion m;
  m.robot = r;
  m.waypoints = {homes_[r]};
  m.waypoints.insert(m.waypoints.end(), g->approach.begin(), g->approach.end());
  m.held.assign(g->approach.size(), std::nullopt);
  m.support.assign(g->approach.size(), false);
  std::lock_guard lock(mutex_);
  ++stats_.path_calls;
  stats_.path_seconds += Since(t0);
  return m;
}

std::size_t World::num_geometric_states() const {
  std::lock_guard lock(mutex_);
  return grasp_cache_.size();
}

std::optional<Motion> World::PlaceMotion(int r, const std::string& type, const Pose& X_WO) const {
  const auto t0 = Clock::now();
  const auto g = SolveGrasp(r, type, X_WO);
  if (!g) return std::nullopt;
  Motion m;
  m.robot = r;
  const Held held{type, g->X_TO};
  m.waypoints = {homes_[r]};
  for (auto it = g->lift.rbegin(); it != g->lift.rend(); ++it) {
    m.waypoints.push_back(*it);
    m.held.push_back(held);
  }
  for (auto it = g->approach.rbegin() + 1; it != g->approach.rend(); ++it) {
    m.waypoints.push_back(*it);
    m.held.push_back(std::nullopt);
  }
  m.waypoints.push_back(homes_[r]);
  m.held.push_back(std::nullopt);
  m.support.assign(m.held.size(), false);
  m.support[g->lift.size() - 1] = true;
  std::lock_guard lock(mutex_);
  ++stats_.path_calls;
  stats_.path_seconds += Since(t0);
  return m;
}

std::optional<Motion> World::TransferMotion(int r, const std::string& type, const Pose& X_from,
                                            const Pose& X_to, TransferMode mode) const {
  const auto t0 = Clock::now();
  const auto g = SolveGrasp(r, type, X_from);
  if (!g) return std::nullopt;
  const ChainRobot& robot = robots_[r];
  const Pose& X_WB = scene_.robots[r].X_WB;
  const Pose X_WT_from = X_from * g->X_TO.inverse();
  // The tool keeps its orientation; the object lands at X_to's position (upright).
  Pose X_WT_to = X_WT_from;
  X_WT_to.translation() += X_to.translation() - X_from.translation();
  const double h = scene_.sampling.lift_height;
  long calls = 0;
  const Held held{type, g->X_TO};
  std::optional<Motion> result;
  // Down to the destination and the retreat after release are Cartesian lines in both
  // modes; kUpright also crosses at lift height on a Cartesian line.
  const Eigen::VectorXd& q_lifted = g->lift.back();
  std::optional<std::vector<Eigen::VectorXd>> across, down;
  if (mode == TransferMode::kJoint) {
    std::mt19937 rng(scene_.sampling.seed);
    ++calls;
    const IkResult above =
        robot.SolveIk(X_WB, Lifted(X_WT_to, h), q_lifted, scene_.sampling.ik_restarts, rng);
    if (above.found) across = std::vector<Eigen::VectorXd>{q_lifted, above.q};
  } else {
    across = CartesianLine(r, Lifted(X_WT_from, h), Lifted(X_WT_to, h), q_lifted, &calls);
  }
  if (across) down = CartesianLine(r, Lifted(X_WT_to, h), X_WT_to, across->back(), &calls);
  std::optional<std::vector<Eigen::VectorXd>> retreat;
  const GraspSpec* spec = nullptr;
  for (const auto& gs : scene_.robots[r].grasps)
    if (gs.object_type == type) spec = &gs;
  if (down && spec)
    retreat = CartesianLine(r, X_WT_to, X_WT_to * Eigen::Translation3d(spec->approach), down->back(), &calls);
  if (retreat) {
    Motion m;
    m.robot = r;
    auto add = [&](const std::vector<Eigen::VectorXd>& qs, bool holding) {
      for (std::size_t i = 1; i < qs.size(); ++i) {
        m.waypoints.push_back(qs[i]);
        m.held.push_back(holding ? std::optional<Held>(held) : std::nullopt);
        m.support.push_back(false);
      }
    };
    m.waypoints.push_back(g->lift.front());
    add(g->lift, true);
    add(*across, true);
    add(*down, true);
    add(*retreat, false);
    m.waypoints.push_back(homes_[r]);
    m.held.push_back(std::nullopt);
    m.support.push_back(false);
    // Only the first lift segment and the last lowering segment touch the support.
    std::fill(m.support.begin(), m.support.end(), false);
    m.support.front() = true;
    for (std::size_t i = m.held.size(); i-- > 0;) {
      if (m.held[i]) {
        m.support[i] = true;
        break;
      }
    }
    result = m;
  }
  std::lock_guard lock(mutex_);
  stats_.ik_calls += calls;
  ++stats_.path_calls;
  stats_.path_seconds += Since(t0);
  return result;
}

double World::SweepStep(const Motion& m) const {
  double R = robots_[m.robot].reach();
  double held_r = 0;
  for (const auto& h : m.held)
    if (h) held_r = std::max(held_r, h->X_TO.translation().norm() + ShapeRadius(type(h->object_type).shape));
  R += held_r;
  // Eq. 2–3 with the L1 norm of the joint step: a point's deviation from the chord of one
  // step is at most R·|Δq|₁²/8 ≤ ε.
  return std::sqrt(8.0 * scene_.epsilon / R);
}

std::vector<Eigen::VectorXd> World::DenseSamples(const Motion& m, std::size_t i, double step) const {
  const Eigen::VectorXd& a = m.waypoints[i];
  const Eigen::VectorXd& b = m.waypoints[i + 1];
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).lpNorm<1>() / step)));
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k <= n; ++k) out.push_back(a + (b - a) * (double(k) / n));
  return out;
}

namespace {
// A swept volume piece tagged with what it came from (for exclusions).
struct Tag {
  bool root = false;
  bool held = false;
  bool held_touching_support = false;
};
}  // namespace

std::string World::MotionKey(const Motion& m) {
  std::string key = std::to_string(m.robot) + "|";
  for (std::size_t i = 0; i < m.waypoints.size(); ++i) {
    key += QKey(m.waypoints[i]);
    if (i < m.held.size()) {
      key += m.held[i] ? "H" + m.held[i]->object_type + PoseKey(m.held[i]->X_TO) : "F";
      key += m.support[i] ? "s" : "";
    }
    key += ";";
  }
  return key;
}

bool World::MotionHitsObject(const Motion& m, const std::string& type_name, const Pose& X_WO) const {
  const std::string key = MotionKey(m) + "#obj:" + type_name + PoseKey(X_WO);
  {
    std::lock_guard lock(mutex_);
    if (auto it = predicate_cache_.find(key); it != predicate_cache_.end()) return it->second;
  }
  bool hit = false;
  if (options_.exact_predicates) {
    const auto t0 = Clock::now();
    hit = ExactMotionHitsObject(m, type_name, X_WO);
    std::lock_guard lock(mutex_);
    ++stats_.collision_checks;
    if (hit) ++stats_.positive_checks;
    stats_.collision_seconds += Since(t0);
  } else {
    hit = SweepHitsObject(*Sweep(m), type_name, X_WO);
  }
  std::lock_guard lock(mutex_);
  predicate_cache_[key] = hit;
  return hit;
}

bool World::MotionHitsEnvironment(const Motion& m) const {
  const std::string key = MotionKey(m) + "#env";
  {
    std::lock_guard lock(mutex_);
    if (auto it = predicate_cache_.find(key); it != predicate_cache_.end()) return it->second;
  }
  bool hit = false;
  if (options_.exact_predicates) {
    const auto t0 = Clock::now();
    hit = ExactMotionHitsEnvironment(m);
    std::lock_guard lock(mutex_);
    ++stats_.collision_checks;
    if (hit) ++stats_.positive_checks;
    stats_.collision_seconds += Since(t0);
  } else {
    hit = SweepHitsEnvironment(m, *Sweep(m));
  }
  std::lock_guard lock(mutex_);
  predicate_cache_[key] = hit;
  return hit;
}

std::shared_ptr<const SweptVolume> World::Sweep(const Motion& m) const {
  const std::string key = MotionKey(m);
  {
    std::lock_guard lock(mutex_);
    if (auto it = sweep_cache_.find(key); it != sweep_cache_.end()) return it->second;
  }
  const auto t0 = Clock::now();
  auto sweep = std::make_shared<SweptVolume>();
  const double step = SweepStep(m);
  const double eps = scene_.epsilon;
  const Pose& X_WB = scene_.robots[m.robot].X_WB;
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i) {
    const auto samples = DenseSamples(m, i, step);
    std::vector<std::vector<ConvexBody>> bodies;  // per sample
    for (const auto& q : samples) {
      std::vector<ConvexBody> at;
      for (const auto& [shape, X] : RobotShapes(m.robot, q, false)) at.push_back(BoundingBody(shape, X));
      if (m.held[i]) {
        const Pose X_WT = robots_[m.robot].ToolPose(X_WB, q);
        at.push_back(BoundingBody(type(m.held[i]->object_type).shape, X_WT * m.held[i]->X_TO));
      }
      bodies.push_back(std::move(at));
    }
    for (std::size_t k = 0; k + 1 < bodies.size(); ++k) {
      for (std::size_t b = 0; b < bodies[k].size(); ++b) {
        sweep->pieces.push_back(HullOf(bodies[k][b], bodies[k + 1][b], eps));
        sweep->resting.push_back(m.held[i] && m.support[i] && b + 1 == bodies[k].size());
      }
    }
    // Remember the piece layout: pieces of segment i are stored contiguously; the robot's
    // shapes come first (root first), the held object last.
  }
  std::lock_guard lock(mutex_);
  stats_.sweep_seconds += Since(t0);
  stats_.convex_bodies += static_cast<long>(sweep->pieces.size());
  sweep_cache_[key] = sweep;
  return sweep;
}

bool World::SweepHitsObject(const SweptVolume& sweep, const std::string& type_name, const Pose& X_WO) const {
  const auto t0 = Clock::now();
  const ConvexBody obstacle = BoundingBody(type(type_name).shape, X_WO);
  bool hit = false;
  for (std::size_t i = 0; i < sweep.pieces.size(); ++i) {
    if (sweep.resting[i]) continue;
    if (BodiesIntersect(sweep.pieces[i], obstacle)) {
      hit = true;
      break;
    }
  }
  std::lock_guard lock(mutex_);
  ++stats_.collision_checks;
  if (hit) ++stats_.positive_checks;
  stats_.collision_seconds += Since(t0);
  return hit;
}

bool World::SweepHitsEnvironment(const Motion& m, const SweptVolume& sweep) const {
  const auto t0 = Clock::now();
  // Recompute the piece layout to know which pieces are the root link or a held object
  // touching its support (the first and last held segments).
  const int n_root = static_cast<int>(robots_[m.robot].root_geometry().size()) +
                     [&] {
                       int n = 0;
                       const auto& js = robots_[m.robot].joints();
                       for (std::size_t j = 0; j < js.size() && js[j].dof < 0; ++j)
                         n += static_cast<int>(js[j].child_geometry.size());
                       return n;
                     }();
  const int n_robot = static_cast<int>(RobotShapes(m.robot, homes_[m.robot], false).size());
  const double step = SweepStep(m);
  std::size_t offset = 0;
  bool hit = false;
  for (std::size_t i = 0; i + 1 < m.waypoints.size() && !hit; ++i) {
    const int per = n_robot + (m.held[i] ? 1 : 0);
    const std::size_t count = (DenseSamples(m, i, step).size() - 1) * per;
    const bool support_segment = m.support[i];
    for (std::size_t k = 0; k < count && !hit; ++k) {
      const ConvexBody& p = sweep.pieces[offset + k];
      const int b = static_cast<int>(k % per);
      const bool is_root = b < n_root;
      const bool is_held = b == n_robot;
      if (!is_root && !(is_held && support_segment)) {
        for (const auto& s : static_bodies_) {
          if (BodiesIntersect(p, s)) {
            hit = true;
            break;
          }
        }
      }
      for (int o = 0; o < num_robots() && !hit; ++o) {
        if (o == m.robot) continue;
        for (const auto& s : robot_home_bodies_[o]) {
          if (BodiesIntersect(p, s)) {
            hit = true;
            break;
          }
        }
      }
    }
    offset += count;
  }
  std::lock_guard lock(mutex_);
  ++stats_.collision_checks;
  if (hit) ++stats_.positive_checks;
  stats_.collision_seconds += Since(t0);
  return hit;
}

bool World::ExactMotionHitsObject(const Motion& m, const std::string& type_name, const Pose& X_WO) const {
  const Shape& obstacle = type(type_name).shape;
  const double step = scene_.sampling.validation_step / (robots_[m.robot].reach() + 0.3);
  const Pose& X_WB = scene_.robots[m.robot].X_WB;
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i) {
    for (const auto& q : DenseSamples(m, i, step)) {
      for (const auto& [shape, X] : RobotShapes(m.robot, q, false))
        if (ExactShapesCollide(shape, X, obstacle, X_WO)) return true;
      if (m.held[i] && !m.support[i]) {
        const Pose X_WT = robots_[m.robot].ToolPose(X_WB, q);
        if (ExactShapesCollide(type(m.held[i]->object_type).shape, X_WT * m.held[i]->X_TO, obstacle, X_WO))
          return true;
      }
    }
  }
  return false;
}

bool World::ExactMotionHitsEnvironment(const Motion& m) const {
  const double step = scene_.sampling.validation_step / (robots_[m.robot].reach() + 0.3);
  const Pose& X_WB = scene_.robots[m.robot].X_WB;
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i) {
    const bool support_segment = m.support[i];
    for (const auto& q : DenseSamples(m, i, step)) {
      std::vector<std::pair<Shape, Pose>> moving = RobotShapes(m.robot, q, true);
      const std::size_t n_links = moving.size();
      if (m.held[i]) {
        const Pose X_WT = robots_[m.robot].ToolPose(X_WB, q);
        moving.emplace_back(type(m.held[i]->object_type).shape, X_WT * m.held[i]->X_TO);
      }
      for (std::size_t k = 0; k < moving.size(); ++k) {
        const bool is_held = k == n_links;
        if (!(is_held && support_segment)) {
          for (const auto& s : scene_.statics)
            if (ExactShapesCollide(moving[k].first, moving[k].second, s.shape, s.X_WS)) return true;
        }
        for (int o = 0; o < num_robots(); ++o) {
          if (o == m.robot) continue;
          for (const auto& [shape, X] : RobotShapes(o, homes_[o], false))
            if (ExactShapesCollide(moving[k].first, moving[k].second, shape, X)) return true;
        }
      }
    }
  }
  return false;
}

bool World::Includes(const RegionSpec& region, const std::string& type_name, const Pose& X_WO) const {
  return InsideRegion(type(type_name).shape, X_WO, region, scene_.epsilon);
}

}  // namespace kaboum::tamp
