// The stateful generic externs (paper §6) and the replay of their plans. See state_map.h.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <set>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/tamp/state_map.h"

namespace kaboum::tamp {
namespace {

using Args = std::span<const std::string>;
constexpr const char* kNone = "none";

// FNV-1a: a seed from strings that is the same on every platform (std::hash is not).
std::uint32_t Fnv(std::initializer_list<std::string> parts, std::uint32_t seed) {
  std::uint32_t h = 2166136261u ^ seed;
  for (const auto& p : parts) {
    for (unsigned char c : p) h = (h ^ c) * 16777619u;
    h = (h ^ 0xffu) * 16777619u;
  }
  return h;
}

// The collision oracle: the World's predicates (bounded, or its exact variant; cached) for
// the externs, or the dense exact replay (FCL on the original triangles) for validation.
struct Checker {
  const World& world;
  bool dense_exact = false;

  bool Check(const Motion& m, const MotionCheckRequest& request) const {
    return MotionCollides(world, m, dense_exact ? request.Exact() : request);
  }
  bool Statics(const Motion& m) const { return Check(m, MotionCheckRequest::Statics()); }
  bool Robot(const Motion& m, int other, const Eigen::VectorXd& q,
             const std::optional<Held>& held) const {
    return Check(m, MotionCheckRequest::RobotAt(other, q, held));
  }
  // Against an object; `links_only`: the robot's links, not what it holds.
  bool Object(const Motion& m, const std::string& type, const Pose& X, bool links_only) const {
    return Check(m, links_only ? MotionCheckRequest::ObjectLinks(type, X)
                               : MotionCheckRequest::Object(type, X));
  }
};

const std::string& TypeOf(const World& w, int object) {
  return w.scene().objects[static_cast<std::size_t>(object)].type;
}

std::optional<Held> HeldOf(const World& w, const GeometricState& s, int robot) {
  const int o = s.HeldBy(robot);
  if (o < 0) return std::nullopt;
  return Held{TypeOf(w, o), s.held[static_cast<std::size_t>(o)]->X_TO};
}

// The object a motion carries on its held segments: what its robot holds, else the target
// it grasps.
int CarriedObject(const StateStep& step) {
  const int held = step.during.HeldBy(step.motion.robot);
  return held >= 0 ? held : step.target;
}

// The objects assembled (transitively) into `root`, `root` excluded.
std::vector<int> PartsOf(const GeometricState& s, int root) {
  std::vector<int> parts;
  if (root < 0) return parts;
  for (int o = 0; o < static_cast<int>(s.parent.size()); ++o)
    if (o != root && s.InAssembly(o, root)) parts.push_back(o);
  return parts;
}

// What the first collision of a step hits ("" if none): statics, the other robots as the
// state puts them (with what they hold, unless it is the step's target), and every object
// at its pose except the target, the carried object and its parts; mates only against the
// robot's links. Parts carried with the held object are checked as held objects too.
std::string FirstHit(const World& w, const Checker& check, const StateStep& step,
                     bool parts_too = true) {
  const Motion& m = step.motion;
  const GeometricState& s = step.during;
  if (check.Statics(m)) return "a static obstacle";
  for (int r = 0; r < w.num_robots(); ++r) {
    if (r == m.robot) continue;
    std::optional<Held> held = HeldOf(w, s, r);
    if (held && s.HeldBy(r) == step.target) held.reset();
    if (check.Robot(m, r, s.q[static_cast<std::size_t>(r)], held))
      return "robot " + w.scene().robots[static_cast<std::size_t>(r)].name;
  }
  const int carried = CarriedObject(step);
  for (int o = 0; o < static_cast<int>(s.X_WO.size()); ++o) {
    const auto& attachment = s.held[static_cast<std::size_t>(o)];
    if (o == step.target || (carried >= 0 && s.InAssembly(o, carried)) ||
        (attachment && attachment->robot != m.robot))
      continue;
    bool mate = false;
    for (int root : step.mates) mate = mate || s.InAssembly(o, root);
    if (check.Object(m, TypeOf(w, o), s.X_WO[static_cast<std::size_t>(o)], mate))
      return "object " + w.scene().objects[static_cast<std::size_t>(o)].name;
  }
  if (!parts_too) return {};
  for (int part : step.carried) {
    // The part rides with the held object: the same motion holding the part instead.
    const Pose X_OP = s.X_WO[static_cast<std::size_t>(carried)].inverse() *
                      s.X_WO[static_cast<std::size_t>(part)];
    StateStep aux = step;
    for (auto& h : aux.motion.held)
      if (h) h = Held{TypeOf(w, part), h->X_TO * X_OP};
    if (std::string hit = FirstHit(w, check, aux, false); !hit.empty())
      return "part " + w.scene().objects[static_cast<std::size_t>(part)].name + " hits " + hit;
  }
  return {};
}

// Within the IK tolerances (1e-5 m, 1e-4 rad) with margin.
bool IsClose(const Pose& A, const Pose& B) {
  return (A.translation() - B.translation()).norm() < 1e-4 &&
         Eigen::AngleAxisd(A.linear().transpose() * B.linear()).angle() < 1e-3;
}

enum class Grip { kFree, kCarry, kGrasp, kRelease };

class StateLibrary {
 public:
  StateLibrary(std::shared_ptr<const World> world, std::shared_ptr<StateMap> states,
               StateExternOptions options)
      : world_(std::move(world)),
        states_(std::move(states)),
        options_(std::move(options)),
        check_{*world_, false} {}

  // One motion of robot m.robot in *s: started where *s puts the robot and checked; on
  // success *s becomes the state after it and the step is appended. `grip` says what
  // happens to `target` (kGrasp: gripped at the first held segment) or to the held object
  // (kRelease: let go after the last held segment). The motion's held entries are the
  // grasps the World chose for it (an object is taken as rotationally symmetric about its
  // z axis, so a different grasp yaw re-reads the held object's yaw); after the motion the
  // attachment is its last held entry.
  // `nominal` is where the World planned the carried object to end (a placement, the
  // assembly site): within the IK tolerance of it, the state records it exactly, so that
  // later queries at that pose share the World's caches (and its seeded IK).
  bool Run(GeometricState* s, Motion m, Grip grip, int target, std::vector<int> mates,
           std::vector<StateStep>* steps, const std::optional<Pose>& nominal = std::nullopt) const {
    const World& w = *world_;
    const int r = m.robot;
    KABOUM_DEMAND(!m.waypoints.empty());
    m.waypoints.front() = s->q[static_cast<std::size_t>(r)];
    std::size_t first_held = m.held.size(), last_held = m.held.size();
    for (std::size_t i = 0; i < m.held.size(); ++i)
      if (m.held[i]) {
        if (first_held == m.held.size()) first_held = i;
        last_held = i;
      }
    int object = s->HeldBy(r);
    if (grip == Grip::kGrasp) {
      if (object >= 0) return false;
      object = target;
    }
    const bool holding = first_held < m.held.size();
    if (holding && (object < 0 || m.held[first_held]->object_type != TypeOf(w, object)))
      return false;
    if (!holding && (grip == Grip::kGrasp || grip == Grip::kRelease)) return false;
    StateStep step{m, *s, target, std::move(mates), PartsOf(*s, object)};
    if (!FirstHit(w, check_, step).empty()) return false;
    // The successor.
    const std::size_t o = static_cast<std::size_t>(std::max(object, 0));
    if (grip == Grip::kRelease) {
      s->MoveObject(object, w.ToolPose(r, m.waypoints[last_held + 1]) * m.held[last_held]->X_TO);
      s->held[o].reset();
    } else if (holding) {
      s->held[o] = Attachment{r, m.held[last_held]->X_TO};
    }
    s->q[static_cast<std::size_t>(r)] = m.waypoints.back();
    for (int h = 0; h < static_cast<int>(s->held.size()); ++h)
      if (const auto& a = s->held[static_cast<std::size_t>(h)])
        s->MoveObject(h, w.ToolPose(a->robot, s->q[static_cast<std::size_t>(a->robot)]) * a->X_TO);
    if (nominal && object >= 0 && IsClose(s->X_WO[o], *nominal)) s->MoveObject(object, *nominal);
    steps->push_back(std::move(step));
    return true;
  }

  planner::ExternValue Finish(const std::string& call, const std::string& from, bool ok,
                              const GeometricState& s, std::vector<StateStep> steps) const {
    if (!ok) return planner::ExternValue::Symbol(kNone);
    const std::string to = states_->Intern(s);
    states_->RecordTransition(StateTransition{from, to, call, std::move(steps)});
    return planner::ExternValue::Symbol(to);
  }

  std::string Call(const char* proc, Args a) const {
    std::string c = std::string(proc) + "(";
    for (std::size_t i = 0; i < a.size(); ++i) c += (i ? ", " : "") + a[i];
    return c + ")";
  }
  void Arity(const char* proc, Args a, std::size_t n, const char* expected) const {
    if (a.size() != n)
      throw InvalidArgument("extern " + Call(proc, a) + ": got " + std::to_string(a.size()) +
                            " arguments, expected " + std::to_string(n) + " " + expected);
  }
  // Checks the arity and returns the state the first argument names.
  GeometricState Begin(const char* proc, Args a, std::size_t n, const char* expected) const {
    Arity(proc, a, n, expected);
    return states_->state(a[0]);
  }
  int Robot(const char* proc, Args a, std::size_t i) const {
    const int r = world_->FindRobot(a[i]);
    if (r < 0) Bad(proc, a, i, "a robot");
    return r;
  }
  int Object(const char* proc, Args a, std::size_t i) const {
    const auto& objects = world_->scene().objects;
    for (std::size_t o = 0; o < objects.size(); ++o)
      if (objects[o].name == a[i]) return static_cast<int>(o);
    Bad(proc, a, i, "an object");
  }
  [[noreturn]] void Bad(const char* proc, Args a, std::size_t i, const char* expected) const {
    throw InvalidArgument("extern " + Call(proc, a) + ": argument " + std::to_string(i + 1) + " '" +
                          a[i] + "' is not " + expected + " of scene " +
                          world_->scene().source.string());
  }

  planner::ExternValue Pick(Args a) const {
    constexpr const char* p = "pick";
    GeometricState s = Begin(p, a, 3, "(state, robot, object)");
    const int r = Robot(p, a, 1), o = Object(p, a, 2);
    std::vector<StateStep> steps;
    bool ok = s.HeldBy(r) < 0 && !s.held[static_cast<std::size_t>(o)] &&
              s.parent[static_cast<std::size_t>(o)] < 0;
    if (ok) {
      const auto m =
          PickMotion(*world_, r, TypeOf(*world_, o), s.X_WO[static_cast<std::size_t>(o)]);
      ok = m && Run(&s, *m, Grip::kGrasp, o, {}, &steps);
    }
    return Finish(Call(p, a), a[0], ok, s, std::move(steps));
  }

  // The k-th placement pose of `type` in the placement region: xy uniform in the region's
  // box inset by the type's radius, the object's bottom on the box's bottom face, upright.
  std::optional<Pose> Placement(const std::string& robot, const std::string& object,
                                const std::string& k, const std::string& type) const {
    const Scene& scene = world_->scene();
    const RegionSpec* region = options_.placement_region.empty()
                                   ? (scene.regions.empty() ? nullptr : &scene.regions.front())
                                   : scene.FindRegion(options_.placement_region);
    if (!region) return std::nullopt;
    const Shape& shape = scene.object_types.at(type).shape;
    const double radius =
        shape.kind == Shape::Kind::kBox ? 0.5 * shape.size.head<2>().norm() : shape.radius;
    const double half_height = shape.kind == Shape::Kind::kBox        ? 0.5 * shape.size.z()
                               : shape.kind == Shape::Kind::kCylinder ? 0.5 * shape.length
                                                                      : shape.radius;
    const Eigen::Vector2d half = 0.5 * region->size.head<2>() - Eigen::Vector2d::Constant(radius);
    if (half.minCoeff() <= 0) return std::nullopt;
    std::mt19937 rng(Fnv({robot, object, k}, scene.sampling.seed));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double x = u(rng) * half.x(), y = u(rng) * half.y();
    Pose X = Pose::Identity();
    X.translation() =
        region->X_WR * Eigen::Vector3d(x, y, -0.5 * region->size.z() + half_height + 1e-4);
    return X;
  }

  planner::ExternValue Place(Args a) const {
    constexpr const char* p = "place";
    GeometricState s = Begin(p, a, 4, "(state, robot, object, sample)");
    const int r = Robot(p, a, 1), o = Object(p, a, 2);
    std::vector<StateStep> steps;
    bool ok = s.HeldBy(r) == o;
    const auto X = ok ? Placement(a[1], a[2], a[3], TypeOf(*world_, o)) : std::nullopt;
    if (X) {
      const auto m = PlaceMotion(*world_, r, TypeOf(*world_, o), *X);
      ok = m && Run(&s, *m, Grip::kRelease, o, {}, &steps, X) && !Overlaps(s, r, o);
    }
    return Finish(Call(p, a), a[0], ok && X, s, std::move(steps));
  }

  // Does the placed object `o` at rest come within ε of another object? (The sweep skips
  // the held object on the last, support, segment of a placement.) Robot r as in s.
  bool Overlaps(const GeometricState& s, int r, int o) const {
    const Eigen::VectorXd& q = s.q[static_cast<std::size_t>(r)];
    Motion still;
    still.robot = r;
    still.waypoints = {q, q};
    const Pose X_WT = world_->ToolPose(r, q);
    still.held = {Held{TypeOf(*world_, o), X_WT.inverse() * s.X_WO[static_cast<std::size_t>(o)]}};
    still.support = {false};
    for (int other = 0; other < static_cast<int>(s.X_WO.size()); ++other) {
      if (other == o || s.held[static_cast<std::size_t>(other)]) continue;
      if (MotionCollides(*world_, still,
                         MotionCheckRequest::Object(TypeOf(*world_, other),
                                                    s.X_WO[static_cast<std::size_t>(other)])))
        return true;
    }
    return false;
  }

  // sampling.transit "sampling": the move plans around the statics, every object not
  // carried by r at its pose in s, and the other robots as s has them, sweeping the held
  // object and the parts assembled into it (World::
  // PlanTransitMotion, transit.h); the direct motion stays when no path is found.
  Motion PlannedMove(const GeometricState& s, int r, const Eigen::VectorXd& q,
                     const Motion& direct) const {
    TransitQuery query{
        .robot = r, .q_start = direct.waypoints.front(), .q_goal = q, .held = direct.held.front()};
    const int carried = s.HeldBy(r);
    const std::vector<int> parts = PartsOf(s, carried);
    // The parts assembled into the held object ride with it (as FirstHit checks them).
    for (const int part : parts) {
      const Pose X_OP = s.X_WO[static_cast<std::size_t>(carried)].inverse() *
                        s.X_WO[static_cast<std::size_t>(part)];
      query.carried.push_back(Held{TypeOf(*world_, part), query.held->X_TO * X_OP});
    }
    for (std::size_t o = 0; o < s.X_WO.size(); ++o) {
      const int object = static_cast<int>(o);
      if (object == carried || std::find(parts.begin(), parts.end(), object) != parts.end())
        continue;
      query.objects.push_back({TypeOf(*world_, object), s.X_WO[o]});
    }
    for (int other = 0; other < world_->num_robots(); ++other)
      if (other != r)
        query.others.push_back(
            {other, s.q[static_cast<std::size_t>(other)], HeldOf(*world_, s, other)});
    auto planned = PlanTransitMotion(*world_, query);
    return planned ? planned.value() : direct;
  }

  planner::ExternValue Move(Args a) const {
    constexpr const char* p = "move";
    GeometricState s = Begin(p, a, 3, "(state, robot, sample)");
    const int r = Robot(p, a, 1);
    const geometry::RobotModel& model = world_->robot(r);
    std::mt19937 rng(Fnv({a[1], a[2]}, world_->scene().sampling.seed));
    std::uniform_real_distribution<double> u(-options_.move_spread, options_.move_spread);
    Eigen::VectorXd q = world_->home(r);
    for (int d = 0; d < q.size(); ++d)
      q[d] = std::clamp(q[d] + u(rng), model.lower_limits()[d], model.upper_limits()[d]);
    Motion m;
    m.robot = r;
    m.waypoints = {s.q[static_cast<std::size_t>(r)], q};
    m.held = {HeldOf(*world_, s, r)};
    m.support = {false};
    if (world_->scene().sampling.transit == SamplingSpec::Transit::kSampling)
      m = PlannedMove(s, r, q, m);
    std::vector<StateStep> steps;
    const bool ok = (m.waypoints[0] - q).norm() > 1e-9 && Run(&s, m, Grip::kCarry, -1, {}, &steps);
    return Finish(Call(p, a), a[0], ok, s, std::move(steps));
  }

  planner::ExternValue Handover(Args a) const {
    constexpr const char* p = "handover";
    GeometricState s = Begin(p, a, 4, "(state, giving robot, object, taking robot)");
    const int g = Robot(p, a, 1), o = Object(p, a, 2), t = Robot(p, a, 3);
    std::vector<StateStep> steps;
    const std::string& type = TypeOf(*world_, o);
    bool ok = g != t && s.HeldBy(g) == o && s.HeldBy(t) < 0 && PartsOf(s, o).empty();
    const auto h = ok ? PlanHandover(*world_, g, type, t)
                      : Expected<HandoverMotions, MotionFailure>(MakeUnexpected(MotionFailure{}));
    if (h) {
      // present (giver, holding) → approach (taker, free; then it grips) → release
      // (giver retreats, free) → lift (taker, holding).
      const auto approach = GraspMotion(*world_, t, type, h->X_WO);
      Motion lift = h->take;
      ok = approach.has_value();
      if (ok) {
        const std::size_t n = approach->waypoints.size() - 1;
        lift.waypoints.erase(lift.waypoints.begin(),
                             lift.waypoints.begin() + static_cast<std::ptrdiff_t>(n));
        lift.held.erase(lift.held.begin(), lift.held.begin() + static_cast<std::ptrdiff_t>(n));
        lift.support.erase(lift.support.begin(),
                           lift.support.begin() + static_cast<std::ptrdiff_t>(n));
        if (lift.stages.size() >= n)
          lift.stages.erase(lift.stages.begin(),
                            lift.stages.begin() + static_cast<std::ptrdiff_t>(n));
        for (std::size_t i = 0; i < lift.support.size(); ++i) lift.support[i] = false;
      }
      ok = ok && Run(&s, h->present, Grip::kCarry, -1, {}, &steps, h->X_WO) &&
           Run(&s, *approach, Grip::kFree, o, {}, &steps);
      if (ok) {
        // The taker grips: the object's attachment moves to it.
        const Pose X_WT = world_->ToolPose(t, s.q[static_cast<std::size_t>(t)]);
        s.held[static_cast<std::size_t>(o)] =
            Attachment{t, X_WT.inverse() * s.X_WO[static_cast<std::size_t>(o)]};
        ok = Run(&s, h->release, Grip::kFree, o, {}, &steps) &&
             Run(&s, lift, Grip::kCarry, -1, {}, &steps);
      }
    }
    return Finish(Call(p, a), a[0], ok && h, s, std::move(steps));
  }

  planner::ExternValue Assemble(Args a) const {
    constexpr const char* p = "assemble";
    GeometricState s = Begin(p, a, 4, "(state, robot, child object, parent object)");
    const int r = Robot(p, a, 1), c = Object(p, a, 2), par = Object(p, a, 3);
    const AssemblySpec* spec =
        world_->scene().FindAssembly(TypeOf(*world_, par), TypeOf(*world_, c));
    std::vector<StateStep> steps;
    bool ok = spec && c != par && s.HeldBy(r) == c && !s.held[static_cast<std::size_t>(par)];
    ok = ok && Insert(&s, r, c, par, *spec, &steps);
    return Finish(Call(p, a), a[0], ok, s, std::move(steps));
  }

  // Robot r inserts the held child c into `par` at its pose in *s (spec.X_PC) and lets go:
  // the parts of `par` are the motion's mates.
  bool Insert(GeometricState* s, int r, int c, int par, const AssemblySpec& spec,
              std::vector<StateStep>* steps) const {
    const Pose X = s->X_WO[static_cast<std::size_t>(par)] * spec.X_PC;
    const auto m = PlaceMotion(*world_, r, TypeOf(*world_, c), X);
    if (!m || !Run(s, *m, Grip::kRelease, c, {par}, steps, X)) return false;
    s->parent[static_cast<std::size_t>(c)] = par;
    return true;
  }

  planner::ExternValue AssembleBimanual(Args a) const {
    constexpr const char* p = "assembleBimanual";
    GeometricState s =
        Begin(p, a, 5, "(state, holding robot, parent object, inserting robot, child object)");
    const int h = Robot(p, a, 1), par = Object(p, a, 2), r = Robot(p, a, 3), c = Object(p, a, 4);
    const AssemblySpec* spec =
        world_->scene().FindAssembly(TypeOf(*world_, par), TypeOf(*world_, c));
    std::vector<StateStep> steps;
    bool ok =
        spec && !spec->site.empty() && h != r && c != par && s.HeldBy(h) == par && s.HeldBy(r) == c;
    if (ok) {
      const Pose X_site = world_->scene().FindLocation(spec->site)->X_WL;
      const auto present = PresentMotion(*world_, h, TypeOf(*world_, par), X_site);
      ok = present && Run(&s, *present, Grip::kCarry, -1, {}, &steps, X_site) &&
           Insert(&s, r, c, par, *spec, &steps);
    }
    return Finish(Call(p, a), a[0], ok, s, std::move(steps));
  }

  const World& world() const { return *world_; }

 private:
  std::shared_ptr<const World> world_;
  std::shared_ptr<StateMap> states_;
  StateExternOptions options_;
  Checker check_;
};

}  // namespace

const std::vector<std::string>& StateExternNames() {
  static const std::vector<std::string> kNames = {"pick",     "place",    "move",
                                                  "handover", "assemble", "assembleBimanual"};
  return kNames;
}

void RegisterStateExterns(planner::ExternRegistry& registry, std::shared_ptr<const World> world,
                          std::shared_ptr<StateMap> states, StateExternOptions options) {
  if (!world || !states)
    throw InvalidArgument("RegisterStateExterns: world and state map must not be null");
  if (&states->world().model() != &world->model())
    throw InvalidArgument("RegisterStateExterns: the state map was built on another world");
  auto lib =
      std::make_shared<const StateLibrary>(std::move(world), std::move(states), std::move(options));
  registry.Register("pick", [lib](Args a) { return lib->Pick(a); });
  registry.Register("place", [lib](Args a) { return lib->Place(a); });
  registry.Register("move", [lib](Args a) { return lib->Move(a); });
  registry.Register("handover", [lib](Args a) { return lib->Handover(a); });
  registry.Register("assemble", [lib](Args a) { return lib->Assemble(a); });
  registry.Register("assembleBimanual", [lib](Args a) { return lib->AssembleBimanual(a); });
}

namespace {

// The domain's state-symbol function: 0-ary, valued in the first argument type of a
// stateful extern; empty if none.
std::string StateFunction(const planner::Task& task) {
  const planner::Domain& d = *task.domain;
  for (const auto& e : d.externs) {
    bool stateful = false;
    for (const auto& n : StateExternNames()) stateful = stateful || n == e.name;
    if (!stateful || e.parameter_types.empty()) continue;
    for (const auto& f : d.functions)
      if (f.parameter_types.empty() && f.value_type == e.parameter_types.front()) return f.name;
  }
  return {};
}

}  // namespace

bool UsesStateExterns(const planner::Task& task) {
  return task.domain && !StateFunction(task).empty();
}

std::string StateSymbolFunction(const planner::Task& task) {
  return task.domain ? StateFunction(task) : std::string();
}

std::string InitialStateSymbol(const planner::Task& task) {
  const std::string function = StateSymbolFunction(task);
  if (function.empty()) return {};
  const auto& functions = task.domain->functions;
  const auto f = std::find_if(functions.begin(), functions.end(),
                              [&](const auto& d) { return d.name == function; });
  const int index = static_cast<int>(f - functions.begin());
  auto is_function = [&](const planner::Term& t) {
    return t.kind == planner::Term::Kind::kFunction && t.index == index && t.args.empty();
  };
  for (const planner::Effect& e : task.problem.init) {
    if (e.kind != planner::Effect::Kind::kAdd || e.database != planner::Database::kKf ||
        !e.positive || e.atom.kind != planner::Atom::Kind::kEquals || e.atom.args.size() != 2)
      continue;
    for (int side = 0; side < 2; ++side) {
      const planner::Term& value = e.atom.args[static_cast<std::size_t>(1 - side)];
      if (is_function(e.atom.args[static_cast<std::size_t>(side)]) &&
          value.kind == planner::Term::Kind::kObject && value.index >= 0 &&
          static_cast<std::size_t>(value.index) < task.num_objects())
        return task.object(static_cast<std::size_t>(value.index)).name;
    }
  }
  return {};
}

std::vector<std::string> StateSymbolsAlong(const planner::Task& task,
                                           std::span<const planner::ExecutedStep> steps,
                                           const planner::ExternRegistry& registry) {
  if (StateSymbolFunction(task).empty()) {
    throw InvalidArgument("StateSymbolsAlong: domain '" +
                          (task.domain ? task.domain->name : std::string()) +
                          "' has no state-symbol function (it uses no stateful extern)");
  }
  std::vector<std::string> out = {InitialStateSymbol(task)};
  planner::Task at = task;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    // One step at a time: the symbol is only readable from a progressed task's knowledge.
    at = planner::ProgressTask(at, steps.subspan(i, 1), registry).task;
    out.push_back(InitialStateSymbol(at));
  }
  return out;
}

ReplayResult ReplayStatePlan(const World& world, const StateMap& states, const planner::Task& task,
                             const planner::PlanTree& plan,
                             const planner::ExternRegistry& registry) {
  ReplayResult result;
  if (plan.empty()) return ReplayResult{false, 0, 0, 0, "empty plan"};
  const std::string function = task.domain ? StateFunction(task) : std::string();
  if (function.empty())
    return ReplayResult{false, 0, 0, 0, "the domain has no state-symbol function"};
  planner::ValidateOptions options;
  options.trace_terms = {function};
  const planner::ValidationResult v = planner::ValidatePlan(task, plan, registry, options);
  result.branches = plan.num_leaves();
  if (!v.valid) {
    result.error = "symbolic validation: " + v.error;
    return result;
  }
  const Checker exact{world, true};
  for (std::size_t i = 0; i < plan.nodes.size(); ++i) {
    const planner::PlanNode& node = plan.nodes[i];
    if (node.kind != planner::PlanNode::Kind::kAction || !v.trace[i].visited) continue;
    const std::string where = "node " + std::to_string(i) + " " + node.ActionText();
    const std::string& from = v.trace[i].before.at(0);
    const std::string& to = v.trace[i].after.at(0);
    if (from == to) continue;
    const auto transition = states.FindTransition(from, to);
    if (!transition) {
      result.error = where + ": no recorded motions from " + from + " to " + to;
      return result;
    }
    for (const StateStep& step : transition->steps) {
      const Motion& m = step.motion;
      const geometry::RobotModel& model = world.robot(m.robot);
      ++result.motions;
      result.waypoints += m.waypoints.size();
      if ((m.waypoints.front() - step.during.q[static_cast<std::size_t>(m.robot)]).norm() > 1e-9) {
        result.error = where + ": a motion of " + transition->call +
                       " does not start where its state puts the robot";
        return result;
      }
      for (const auto& q : m.waypoints)
        for (int d = 0; d < q.size(); ++d)
          if (q[d] < model.lower_limits()[d] - 1e-9 || q[d] > model.upper_limits()[d] + 1e-9) {
            result.error =
                where + ": a waypoint of " + transition->call + " is outside the joint limits";
            return result;
          }
      if (std::string hit = FirstHit(world, exact, step); !hit.empty()) {
        result.error =
            where + ": " + transition->call + " collides with " + hit + " (exact replay)";
        return result;
      }
    }
  }
  result.valid = true;
  return result;
}

}  // namespace kaboum::tamp
