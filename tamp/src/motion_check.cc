// Motion checking over a World (motion_check.h): swept volumes, the bounded and exact
// predicates and their cache, collision explanations, region inclusion.
#include "kaboum/tamp/motion_check.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <tuple>

#include "kaboum/common/check.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/tamp/world.h"
#include "world_internal.h"

namespace kaboum::tamp {

namespace g = kaboum::geometry;
using internal::Clock;
using internal::Count;
using internal::Failure;
using internal::TablesOf;

namespace {

// g::ExactCollide, answered "no" without FCL when `cull` and the meshes' bounding balls are
// apart (most pairs of a dense replay are far apart; FCL would answer "no" too, after
// building its traversal). A World with exact predicates (the paper's conventional
// baseline, table 3) does not cull: its documented figures are FCL on every pair; the
// dense replay of a bounded World does.
bool Collide(bool cull, const g::ExactMesh& a, const Pose& X_WA, const g::ExactMesh& b,
             const Pose& X_WB) {
  return (!cull || g::ExactBallsOverlap(a, X_WA, b, X_WB)) && g::ExactCollide(a, X_WA, b, X_WB);
}

bool SameHeld(const std::optional<Held>& a, const std::optional<Held>& b) {
  if (!a || !b) return !a && !b;
  return a->object_type == b->object_type && a->X_TO.isApprox(b->X_TO, 1e-12);
}

// What a predicate key appends to its motion's key.
enum PredicateTag : std::int64_t {
  kObjectTag = 1,
  kLinksTag,
  kEnvironmentTag,
  kStaticsTag,
  kRobotTag
};

std::vector<Eigen::VectorXd> DenseSamples(const WorldModel& wm, const Motion& m, std::size_t i) {
  // Exact replay moves any point of the robot (or what it holds, ≤ 0.3 m beyond its reach)
  // at most about validation_step between samples (L1 joint step times the lever arm).
  const double step = wm.scene().sampling.validation_step / (wm.robot_data(m.robot).reach + 0.3);
  const Eigen::VectorXd& a = m.waypoints[i];
  const Eigen::VectorXd& b = m.waypoints[i + 1];
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).lpNorm<1>() / step)));
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k <= n; ++k) out.push_back(a + (b - a) * (double(k) / n));
  return out;
}

}  // namespace

QuantisedKey internal::MotionKey(const Motion& m) {
  QuantisedKey key;
  key.AddInt(m.robot).AddInt(static_cast<std::int64_t>(m.waypoints.size()));
  for (std::size_t i = 0; i < m.waypoints.size(); ++i) {
    key.Add(m.waypoints[i]);
    if (i < m.held.size()) {
      AddHeld(key, m.held[i]);
      key.AddInt(i < m.support.size() && m.support[i] ? 1 : 0);
    }
  }
  return key;
}

namespace {

std::shared_ptr<const SweptVolume> SweepWithKey(const World& world, const Motion& m,
                                                const QuantisedKey& key);
bool ExactHitsObject(const World& world, const Motion& m, const std::string& type_name,
                     const Pose& X_WO, bool held_too);
bool ExactHitsEnvironment(const World& world, const Motion& m, bool other_robots);
bool ExactHitsRobotAt(const World& world, const Motion& m, int other,
                      const Eigen::VectorXd& q_other, const std::optional<Held>& held_other);
bool SweepHitsObject(const World& world, const SweptVolume& sweep, const std::string& type_name,
                     const Pose& X_WO, bool held_too);
bool SweepHitsEnvironment(const World& world, const Motion& m, const SweptVolume& sweep);
bool ExactEnvironment(const World& world, const Motion& m);
bool ExactStatics(const World& world, const Motion& m);

void CountCheck(const World& world, bool hit, Clock::time_point t0) {
  std::lock_guard lock(TablesOf(world).mutex);
  Count(world, &GeometryStats::collision_checks, 1);
  if (hit) Count(world, &GeometryStats::positive_checks, 1);
  Count(world, &GeometryStats::collision_seconds, SecondsSince(t0));
}

// The cached answer (and *cached = true), or compute() stored.
bool CachedPredicate(const World& world, const QuantisedKey& key,
                     const std::function<bool()>& compute, bool* cached) {
  {
    std::lock_guard lock(TablesOf(world).mutex);
    if (auto it = TablesOf(world).predicate.find(key); it != TablesOf(world).predicate.end()) {
      Count(world, &GeometryStats::predicate_cache_hits, 1);
      *cached = true;
      return it->second;
    }
  }
  const bool hit = compute();
  std::lock_guard lock(TablesOf(world).mutex);
  TablesOf(world).predicate[key] = hit;
  return hit;
}

bool HitsObject(const World& world, const Motion& m, const std::string& type_name, const Pose& X_WO,
                bool held_too, bool* cached) {
  const WorldModel& wm = world.model();
  // The motion key is built once per query (it is long: every waypoint) and shared by the
  // predicate and the swept-volume caches.
  const QuantisedKey motion_key = internal::MotionKey(m);
  QuantisedKey key = motion_key;
  key.AddInt(held_too ? kObjectTag : kLinksTag).Add(type_name).Add(X_WO);
  return CachedPredicate(
      world, key,
      [&] {
        if (!wm.options().exact_predicates)
          return SweepHitsObject(world, *SweepWithKey(world, m, motion_key), type_name, X_WO,
                                 held_too);
        const auto t0 = Clock::now();
        const bool hit = ExactHitsObject(world, m, type_name, X_WO, held_too);
        CountCheck(world, hit, t0);
        return hit;
      },
      cached);
}

bool HitsEnvironment(const World& world, const Motion& m, bool* cached) {
  const WorldModel& wm = world.model();
  const QuantisedKey motion_key = internal::MotionKey(m);
  QuantisedKey key = motion_key;
  key.AddInt(kEnvironmentTag);
  return CachedPredicate(
      world, key,
      [&] {
        if (!wm.options().exact_predicates)
          return SweepHitsEnvironment(world, m, *SweepWithKey(world, m, motion_key));
        const auto t0 = Clock::now();
        const bool hit = ExactEnvironment(world, m);
        CountCheck(world, hit, t0);
        return hit;
      },
      cached);
}

bool HitsStatics(const World& world, const Motion& m, bool* cached) {
  const WorldModel& wm = world.model();
  const QuantisedKey motion_key = internal::MotionKey(m);
  QuantisedKey key = motion_key;
  key.AddInt(kStaticsTag);
  return CachedPredicate(
      world, key,
      [&] {
        // The sweep is generated (and timed as sweep generation) before the check's clock.
        const auto sweep =
            wm.options().exact_predicates ? nullptr : SweepWithKey(world, m, motion_key);
        const auto t0 = Clock::now();
        bool hit = false;
        if (sweep) {
          g::PredicateOptions predicate;
          predicate.margin = wm.predicate_margin();
          hit = g::SweptCollides(sweep->all, sweep->vs_statics, wm.statics_scene(), predicate);
        } else {
          hit = ExactStatics(world, m);
        }
        CountCheck(world, hit, t0);
        return hit;
      },
      cached);
}

std::shared_ptr<const SweptVolume> SweepWithKey(const World& world, const Motion& m,
                                                const QuantisedKey& key) {
  const WorldModel& wm = world.model();
  {
    std::lock_guard lock(TablesOf(world).mutex);
    if (auto it = TablesOf(world).sweep.find(key); it != TablesOf(world).sweep.end()) {
      Count(world, &GeometryStats::sweep_cache_hits, 1);
      return it->second;
    }
  }
  KABOUM_DEMAND(m.robot >= 0 && m.robot < wm.num_robots());
  KABOUM_DEMAND(m.held.size() + 1 == m.waypoints.size() && m.support.size() == m.held.size());
  const auto t0 = Clock::now();
  const WorldModel::Robot& rd = wm.robot_data(m.robot);
  auto sweep = std::make_shared<SweptVolume>();
  g::SweptVolume& all = sweep->all;
  all.epsilon = wm.scene().epsilon;
  g::SweptVolumeOptions options;
  options.epsilon = wm.scene().epsilon;
  // One ComputeSweptVolume call per run of consecutive segments carrying the same object;
  // their pieces are stored once, in one allocation (the first run's taken as they are when
  // it is the only one), and the views hold indices.
  std::vector<std::pair<std::size_t, g::SweptVolume>> parts;  // (first segment, its pieces)
  for (std::size_t begin = 0; begin + 1 < m.waypoints.size();) {
    std::size_t end = begin + 1;  // segments begin … end-1
    while (end + 1 < m.waypoints.size() && SameHeld(m.held[end], m.held[begin])) ++end;
    const std::vector<Eigen::VectorXd> path(
        m.waypoints.begin() + static_cast<std::ptrdiff_t>(begin),
        m.waypoints.begin() + static_cast<std::ptrdiff_t>(end) + 1);
    std::vector<g::HeldObject> held;
    if (m.held[begin])
      held.push_back({rd.model->tool_link(), &wm.type_data(m.held[begin]->object_type).body,
                      m.held[begin]->X_TO});
    parts.emplace_back(begin, g::ComputeSweptVolume(*rd.bounded, rd.X_WB, path, options, held));
    begin = end;
  }
  std::vector<std::size_t> firsts;  // each part's first piece in `all`
  if (parts.size() == 1) {
    firsts.push_back(0);
    all.pieces = std::move(parts.front().second.pieces);
  } else {
    std::size_t total = 0;
    for (const auto& [begin, part] : parts) total += part.pieces.size();
    all.pieces.reserve(total);
    for (const auto& [begin, part] : parts) {
      firsts.push_back(all.pieces.size());
      all.pieces.insert(all.pieces.end(), part.pieces.begin(), part.pieces.end());
    }
  }
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const std::size_t begin = parts[p].first;
    const std::size_t last_segment =  // of this part
        (p + 1 < parts.size() ? parts[p + 1].first : m.waypoints.size() - 1) - 1;
    const std::size_t stop = p + 1 < parts.size() ? firsts[p + 1] : all.pieces.size();
    for (std::size_t i = firsts[p]; i < stop; ++i) {
      g::SweptPiece& piece = all.pieces[i];
      const std::size_t segment = std::min(
          begin + static_cast<std::size_t>(std::max(0.0, std::floor(piece.s0))), last_segment);
      piece.s0 += static_cast<double>(begin);
      piece.s1 += static_cast<double>(begin);
      all.bounds.Extend(piece.box);
      const bool resting = piece.link < 0 && m.support[segment];
      const bool root = piece.link >= 0 && rd.rigid_with_root[piece.link];
      const auto index = static_cast<std::uint32_t>(i);
      if (!resting) sweep->vs_objects.Add(all, index);
      if (!resting && !root) sweep->vs_statics.Add(all, index);
      if (piece.link >= 0) sweep->robot_only.Add(all, index);
    }
  }
  std::lock_guard lock(TablesOf(world).mutex);
  Count(world, &GeometryStats::sweep_seconds, SecondsSince(t0));
  Count(world, &GeometryStats::convex_bodies, static_cast<long>(sweep->all.size()));
  TablesOf(world).sweep[key] = sweep;
  return sweep;
}

bool SweepHitsObject(const World& world, const SweptVolume& sweep, const std::string& type_name,
                     const Pose& X_WO, bool held_too) {
  const WorldModel& wm = world.model();
  const auto t0 = Clock::now();
  g::PredicateOptions predicate;
  predicate.margin = wm.predicate_margin();
  const bool hit = g::SweptCollides(sweep.all, held_too ? sweep.vs_objects : sweep.robot_only,
                                    wm.type_body(type_name), X_WO, predicate);
  CountCheck(world, hit, t0);
  return hit;
}

bool SweepHitsEnvironment(const World& world, const Motion& m, const SweptVolume& sweep) {
  const WorldModel& wm = world.model();
  const auto t0 = Clock::now();
  g::PredicateOptions predicate;
  predicate.margin = wm.predicate_margin();
  const bool hit = g::SweptCollides(sweep.all, sweep.vs_statics, wm.statics_scene(), predicate) ||
                   g::SweptCollides(sweep.all, wm.others_at_home_scene(m.robot), predicate);
  CountCheck(world, hit, t0);
  return hit;
}

bool ExactHitsObject(const World& world, const Motion& m, const std::string& type_name,
                     const Pose& X_WO, bool held_too) {
  const WorldModel& wm = world.model();
  const bool cull = !wm.options().exact_predicates;
  const WorldModel::Robot& rd = wm.robot_data(m.robot);
  const WorldModel::ObjectType& obstacle = wm.type_data(type_name);
  std::vector<Pose> poses;
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i) {
    const WorldModel::ObjectType* held =
        held_too && m.held[i] && !m.support[i] ? &wm.type_data(m.held[i]->object_type) : nullptr;
    for (const auto& q : DenseSamples(wm, m, i)) {
      g::ComputeLinkPoses(*rd.model, rd.X_WB, q, &poses);
      for (std::size_t l = 0; l < poses.size(); ++l)
        if (const g::ExactMesh* mesh = rd.exact->link_mesh(static_cast<int>(l)))
          if (Collide(cull, *mesh, poses[l], *obstacle.exact, X_WO)) return true;
      if (held && Collide(cull, *held->exact, poses[rd.model->tool_link()] * m.held[i]->X_TO,
                          *obstacle.exact, X_WO))
        return true;
    }
  }
  return false;
}

bool ExactEnvironment(const World& world, const Motion& m) {
  return ExactHitsEnvironment(world, m, true);
}
bool ExactStatics(const World& world, const Motion& m) {
  return ExactHitsEnvironment(world, m, false);
}

bool ExactHitsEnvironment(const World& world, const Motion& m, bool other_robots) {
  const WorldModel& wm = world.model();
  const bool cull = !wm.options().exact_predicates;
  const WorldModel::Robot& rd = wm.robot_data(m.robot);
  std::vector<Pose> poses;
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i) {
    const WorldModel::ObjectType* held =
        m.held[i] ? &wm.type_data(m.held[i]->object_type) : nullptr;
    for (const auto& q : DenseSamples(wm, m, i)) {
      g::ComputeLinkPoses(*rd.model, rd.X_WB, q, &poses);
      // (mesh, pose, checked against statics) of everything that moves.
      std::vector<std::tuple<const g::ExactMesh*, Pose, bool>> moving;
      for (std::size_t l = 0; l < poses.size(); ++l)
        if (const g::ExactMesh* mesh = rd.exact->link_mesh(static_cast<int>(l)))
          moving.emplace_back(mesh, poses[l], !rd.rigid_with_root[l]);
      if (held)
        moving.emplace_back(held->exact.get(), poses[rd.model->tool_link()] * m.held[i]->X_TO,
                            !m.support[i]);
      for (const auto& [mesh, X, vs_statics] : moving) {
        if (vs_statics)
          for (std::size_t s = 0; s < wm.static_meshes().size(); ++s)
            if (Collide(cull, *mesh, X, wm.static_meshes()[s], wm.scene().statics[s].X_WS))
              return true;
        if (other_robots)
          for (const auto& [other, X_other] : rd.others_exact)
            if (Collide(cull, *mesh, X, *other, X_other)) return true;
      }
    }
  }
  return false;
}

bool HitsRobotAt(const World& world, const Motion& m, int other, const Eigen::VectorXd& q_other,
                 const std::optional<Held>& held_other, bool* cached) {
  const WorldModel& wm = world.model();
  KABOUM_DEMAND(other >= 0 && other < wm.num_robots() && other != m.robot);
  const QuantisedKey motion_key = internal::MotionKey(m);
  QuantisedKey key = motion_key;
  key.AddInt(kRobotTag).AddInt(other).Add(q_other);
  AddHeld(key, held_other);
  return CachedPredicate(
      world, key,
      [&] {
        const auto t0 = Clock::now();
        const WorldModel::Robot& od = wm.robot_data(other);
        const std::vector<Pose> poses = wm.LinkPoses(other, q_other);
        const Pose X_WH =
            held_other ? poses[od.model->tool_link()] * held_other->X_TO : Pose::Identity();
        bool hit = false;
        if (!wm.options().exact_predicates) {
          g::PredicateOptions predicate;
          predicate.margin = wm.predicate_margin();
          const SweptVolume& sweep = *SweepWithKey(world, m, motion_key);
          for (std::size_t l = 0; l < od.model->num_links() && !hit; ++l)
            if (!od.model->links()[l].convex.empty())
              hit = g::SweptCollides(sweep.all, od.bounded->link_body(static_cast<int>(l)),
                                     poses[l], predicate);
          if (!hit && held_other)
            hit = g::SweptCollides(sweep.all, sweep.robot_only,
                                   wm.type_body(held_other->object_type), X_WH, predicate);
        } else {
          hit = ExactHitsRobotAt(world, m, other, q_other, held_other);
        }
        CountCheck(world, hit, t0);
        return hit;
      },
      cached);
}

bool ExactHitsRobotAt(const World& world, const Motion& m, int other,
                      const Eigen::VectorXd& q_other, const std::optional<Held>& held_other) {
  const WorldModel& wm = world.model();
  const bool cull = !wm.options().exact_predicates;
  const WorldModel::Robot& od = wm.robot_data(other);
  const std::vector<Pose> poses = wm.LinkPoses(other, q_other);
  const Pose X_WH = held_other ? poses[od.model->tool_link()] * held_other->X_TO : Pose::Identity();
  bool hit = false;
  const WorldModel::Robot& rd = wm.robot_data(m.robot);
  std::vector<Pose> moving;
  for (std::size_t i = 0; i + 1 < m.waypoints.size() && !hit; ++i) {
    const WorldModel::ObjectType* held =
        m.held[i] ? &wm.type_data(m.held[i]->object_type) : nullptr;
    const WorldModel::ObjectType* other_held =
        held_other ? &wm.type_data(held_other->object_type) : nullptr;
    for (const auto& q : DenseSamples(wm, m, i)) {
      g::ComputeLinkPoses(*rd.model, rd.X_WB, q, &moving);
      for (std::size_t l = 0; l < moving.size() && !hit; ++l) {
        const g::ExactMesh* mesh = rd.exact->link_mesh(static_cast<int>(l));
        if (!mesh) continue;
        for (std::size_t k = 0; k < poses.size() && !hit; ++k)
          if (const g::ExactMesh* o = od.exact->link_mesh(static_cast<int>(k)))
            hit = Collide(cull, *mesh, moving[l], *o, poses[k]);
        if (!hit && other_held) hit = Collide(cull, *mesh, moving[l], *other_held->exact, X_WH);
      }
      const Pose X_WM = held ? moving[rd.model->tool_link()] * m.held[i]->X_TO : Pose::Identity();
      for (std::size_t k = 0; held && k < poses.size() && !hit; ++k)
        if (const g::ExactMesh* o = od.exact->link_mesh(static_cast<int>(k)))
          hit = Collide(cull, *held->exact, X_WM, *o, poses[k]);
      if (hit) break;
    }
  }
  return hit;
}

}  // namespace

Expected<MotionFailure, std::string> ExplainCollision(
    const World& world, const Motion& m,
    const std::vector<std::pair<std::string, PlacedObject>>& objects) {
  const WorldModel& wm = world.model();
  KABOUM_DEMAND(m.robot >= 0 && m.robot < wm.num_robots());
  const WorldModel::Robot& rd = wm.robot_data(m.robot);
  const g::RobotModel& model = *rd.model;
  // Every body a moving part may hit: (name, mesh, pose, is a static obstacle).
  struct Obstacle {
    std::string name;
    const g::ExactMesh* mesh;
    Pose X;
    bool is_static;
    const g::BoundedBody* body;
  };
  std::vector<Obstacle> obstacles;
  for (std::size_t s = 0; s < wm.static_meshes().size(); ++s)
    obstacles.push_back({"static " + wm.scene().statics[s].name, &wm.static_meshes()[s],
                         wm.scene().statics[s].X_WS, true, &wm.statics_scene().bodies()[s].body});
  for (int o = 0; o < wm.num_robots(); ++o) {
    if (o == m.robot) continue;
    const std::vector<Pose> poses = wm.LinkPoses(o, wm.home(o));
    for (std::size_t l = 0; l < wm.robot_data(o).model->num_links(); ++l)
      if (const g::ExactMesh* mesh = wm.robot_data(o).exact->link_mesh(static_cast<int>(l)))
        obstacles.push_back({"robot " + wm.scene().robots[o].name + " link " +
                                 wm.robot_data(o).model->links()[l].name,
                             mesh, poses[l], false,
                             wm.robot_data(o).model->links()[l].convex.empty()
                                 ? nullptr
                                 : &wm.robot_data(o).bounded->link_body(static_cast<int>(l))});
  }
  for (const auto& [name, object] : objects)
    obstacles.push_back({"object " + name, wm.type_data(object.type).exact.get(), object.X_WO,
                         false, &wm.type_data(object.type).body});
  auto failure = [&](std::size_t segment, const std::string& link, const std::string& body,
                     bool within_epsilon) {
    MotionFailure f;
    f.stage = m.stage(segment);
    f.kind = MotionFailure::Kind::kCollision;
    f.robot = wm.scene().robots[m.robot].name;
    f.object = m.held[segment] ? m.held[segment]->object_type : "";
    f.link = link;
    f.body = body;
    f.waypoint = static_cast<int>(segment);
    f.message = std::string(ToString(f.stage)) + " of robot " + f.robot + ": " + link +
                (within_epsilon ? " comes within epsilon of " : " hits ") + body +
                " after waypoint " + std::to_string(segment);
    return f;
  };
  std::vector<Pose> poses;
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i) {
    const WorldModel::ObjectType* held =
        m.held[i] ? &wm.type_data(m.held[i]->object_type) : nullptr;
    for (const auto& q : DenseSamples(wm, m, i)) {
      g::ComputeLinkPoses(model, rd.X_WB, q, &poses);
      for (std::size_t l = 0; l < poses.size(); ++l) {
        const g::ExactMesh* mesh = rd.exact->link_mesh(static_cast<int>(l));
        if (!mesh) continue;
        for (const auto& ob : obstacles)
          if ((!ob.is_static || !rd.rigid_with_root[l]) &&
              g::ExactCollide(*mesh, poses[l], *ob.mesh, ob.X))
            return failure(i, model.links()[l].name, ob.name, false);
      }
      if (held && !m.support[i]) {
        const Pose X_WH = poses[model.tool_link()] * m.held[i]->X_TO;
        for (const auto& ob : obstacles)
          if (g::ExactCollide(*held->exact, X_WH, *ob.mesh, ob.X))
            return failure(i, "held " + m.held[i]->object_type, ob.name, false);
      }
    }
  }
  // Only the bounded model collides: the first swept piece within ε of a body.
  const SweptVolume& sweep = *Sweep(world, m);
  g::PredicateOptions predicate;
  predicate.margin = wm.predicate_margin();
  for (const g::SweptPiece& piece : sweep.all.pieces) {
    const std::size_t segment =
        std::min(static_cast<std::size_t>(std::max(0.0, std::floor(piece.s0))), m.held.size() - 1);
    if (piece.link < 0 && m.support[segment]) continue;
    g::SweptVolume one;
    one.epsilon = sweep.all.epsilon;
    one.pieces.push_back(piece);
    one.bounds = piece.box;
    for (const auto& ob : obstacles) {
      if (!ob.body || (ob.is_static && piece.link >= 0 && rd.rigid_with_root[piece.link])) continue;
      if (g::SweptCollides(one, *ob.body, ob.X, predicate))
        return failure(segment,
                       piece.link >= 0 ? model.links()[piece.link].name
                                       : "held " + m.held[segment]->object_type,
                       ob.name, true);
    }
  }
  return MakeUnexpected(
      std::string("neither the exact nor the bounded model of the motion collides"));
}

MotionFailure CollisionFailure(const World& world, const Motion& m, const std::string& what,
                               const std::vector<std::pair<std::string, PlacedObject>>& objects) {
  if (auto f = ExplainCollision(world, m, objects)) return *f;
  const WorldModel& wm = world.model();
  return Failure(MotionStage::kUnknown, MotionFailure::Kind::kCollision,
                 wm.scene().robots[m.robot].name, "", what + " collides");
}

bool Includes(const World& world, const RegionSpec& region, const std::string& type_name,
              const Pose& X_WO) {
  const WorldModel& wm = world.model();
  // The region box trimmed by ε: every vertex of the object's bounding hull must lie ε
  // inside the box's planes.
  Shape box;
  box.size = region.size;
  const g::ConvexSet outer = {g::ComputeConvexHull(ShapeMesh(box).vertices)};
  return g::BodyInside(wm.type_body(type_name), X_WO, outer, region.X_WR, wm.scene().epsilon);
}

MotionCheckRequest MotionCheckRequest::Object(std::string type, const Pose& X_WO) {
  MotionCheckRequest r;
  r.target = Target::kObject;
  r.object_type = std::move(type);
  r.X_WO = X_WO;
  return r;
}

MotionCheckRequest MotionCheckRequest::ObjectLinks(std::string type, const Pose& X_WO) {
  MotionCheckRequest r = Object(std::move(type), X_WO);
  r.held_too = false;
  return r;
}

MotionCheckRequest MotionCheckRequest::Environment() { return {}; }

MotionCheckRequest MotionCheckRequest::Statics() {
  MotionCheckRequest r;
  r.target = Target::kStatics;
  return r;
}

MotionCheckRequest MotionCheckRequest::RobotAt(int other, Eigen::VectorXd q_other,
                                               std::optional<Held> held_other) {
  MotionCheckRequest r;
  r.target = Target::kRobotAt;
  r.other = other;
  r.q_other = std::move(q_other);
  r.held_other = std::move(held_other);
  return r;
}

MotionCheckRequest MotionCheckRequest::Exact() const {
  MotionCheckRequest r = *this;
  r.method = Method::kExact;
  return r;
}

MotionCheckResult CheckMotion(const World& world, const Motion& m,
                              const MotionCheckRequest& request) {
  using Target = MotionCheckRequest::Target;
  MotionCheckResult result;
  if (request.target == Target::kRobotAt)
    KABOUM_DEMAND(request.other >= 0 && request.other < world.num_robots() &&
                  request.other != m.robot);
  if (request.method == MotionCheckRequest::Method::kExact) {
    switch (request.target) {
      case Target::kObject:
        result.collides =
            ExactHitsObject(world, m, request.object_type, request.X_WO, request.held_too);
        break;
      case Target::kEnvironment:
        result.collides = ExactEnvironment(world, m);
        break;
      case Target::kStatics:
        result.collides = ExactStatics(world, m);
        break;
      case Target::kRobotAt:
        result.collides =
            ExactHitsRobotAt(world, m, request.other, request.q_other, request.held_other);
        break;
    }
    return result;
  }
  switch (request.target) {
    case Target::kObject:
      result.collides =
          HitsObject(world, m, request.object_type, request.X_WO, request.held_too, &result.cached);
      break;
    case Target::kEnvironment:
      result.collides = HitsEnvironment(world, m, &result.cached);
      break;
    case Target::kStatics:
      result.collides = HitsStatics(world, m, &result.cached);
      break;
    case Target::kRobotAt:
      result.collides =
          HitsRobotAt(world, m, request.other, request.q_other, request.held_other, &result.cached);
      break;
  }
  return result;
}

bool MotionCollides(const World& world, const Motion& m, const MotionCheckRequest& request) {
  return CheckMotion(world, m, request).collides;
}

std::shared_ptr<const SweptVolume> Sweep(const World& world, const Motion& m) {
  return SweepWithKey(world, m, internal::MotionKey(m));
}

MotionCheckResult CheckSweep(const World& world, const Motion& m, const SweptVolume& sweep,
                             const MotionCheckRequest& request) {
  MotionCheckResult result;
  switch (request.target) {
    case MotionCheckRequest::Target::kObject:
      result.collides =
          SweepHitsObject(world, sweep, request.object_type, request.X_WO, request.held_too);
      break;
    case MotionCheckRequest::Target::kEnvironment:
      result.collides = SweepHitsEnvironment(world, m, sweep);
      break;
    default:
      KABOUM_DEMAND(false && "CheckSweep checks against an object or the environment");
  }
  return result;
}

}  // namespace kaboum::tamp
