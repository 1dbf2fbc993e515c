#include "kaboum/tamp/action_motions.h"

#include <algorithm>

#include "kaboum/common/error.h"

namespace kaboum::tamp {
namespace {

using M = ActionBindingSpec::Motion;
using Outcome = Expected<ActionOutcome, ActionFailure>;

Motion Reversed(Motion m) {
  std::reverse(m.waypoints.begin(), m.waypoints.end());
  std::reverse(m.held.begin(), m.held.end());
  std::reverse(m.support.begin(), m.support.end());
  return m;
}

// The index after the last held segment (the waypoint where the tool lets go), 0 if none.
std::size_t AfterLastHeld(const Motion& m) {
  std::size_t last = 0;
  for (std::size_t i = 0; i < m.held.size(); ++i)
    if (m.held[i]) last = i + 1;
  return last;
}

class Semantics {
 public:
  Semantics(const World& world, const GeometricState& state, const ActionBindingSpec& b,
            std::span<const std::string> args)
      : world_(world), scene_(world.scene()), b_(b), args_(args), out_{-1, {}, state, 0} {}

  Outcome Run() {
    switch (b_.motion) {
      case M::kNone:
        return std::move(out_);
      case M::kPick:
      case M::kGrasp:
      case M::kPlace:
      case M::kTransfer:
      case M::kTransferUpright:
        return Simple();
      case M::kReturn:
      case M::kAssemble:
        return OneArmRelease();
      case M::kAssembleBimanual:
        return Bimanual();
      case M::kHandover:
        return Handover();
    }
    return Fail(StageOf(b_.motion), "unknown motion binding");
  }

 private:
  const std::string& Arg(int i) const {
    if (i < 0 || i >= static_cast<int>(args_.size()))
      throw InvalidArgument("scene action binding for '" + b_.action + "' names argument " +
                            std::to_string(i) + " but the action has " +
                            std::to_string(args_.size()));
    return args_[static_cast<std::size_t>(i)];
  }

  // `why`: the World's reason when a motion primitive failed; none when the action's
  // preconditions on the state do not hold (wrong object, not held).
  Unexpected<ActionFailure> Fail(MotionStage stage, std::string what, int robot = -1,
                                 int object = -1,
                                 std::optional<MotionFailure> why = std::nullopt) const {
    ActionFailure f;
    f.stage = stage;
    if (robot >= 0) f.robot = scene_.robots[static_cast<std::size_t>(robot)].name;
    if (object >= 0) f.object = scene_.objects[static_cast<std::size_t>(object)].name;
    if (why && why->object.empty()) why->object = f.object;
    f.what = std::move(what);
    f.why = std::move(why);
    return MakeUnexpected(std::move(f));
  }

  // The scene index of the object argument i, or -1 (failure_ says why).
  int ObjectArg(int i) {
    const std::string& name = Arg(i);
    for (std::size_t o = 0; o < scene_.objects.size(); ++o)
      if (scene_.objects[o].name == name) {
        if (state().removed[o]) {
          failure_ = "'" + name + "' has left the scene";
          return -1;
        }
        return static_cast<int>(o);
      }
    failure_ = "'" + name + "' is not an object of the scene";
    return -1;
  }
  int RobotArg(int i) {
    const int r = world_.FindRobot(Arg(i));
    if (r < 0) failure_ = "'" + Arg(i) + "' is not a robot of the scene";
    return r;
  }

  GeometricState& state() { return out_.after; }
  const std::string& TypeOf(int o) const {
    return scene_.objects[static_cast<std::size_t>(o)].type;
  }
  const std::string& NameOf(int o) const {
    return scene_.objects[static_cast<std::size_t>(o)].name;
  }
  int Holder(int o) {
    return state().held[static_cast<std::size_t>(o)]
               ? state().held[static_cast<std::size_t>(o)]->robot
               : -1;
  }
  NamedPlace Home(int r) const {
    return {scene_.robots[static_cast<std::size_t>(r)].name + "@home", std::nullopt};
  }
  NamedPlace StartOf(int o) const {
    const ObjectSpec& spec = scene_.objects[static_cast<std::size_t>(o)];
    return {spec.location.empty() ? spec.name + "@start" : spec.location, std::nullopt};
  }

  void Add(ActionMotion m, bool counted = true) {
    if (counted) out_.waypoints += m.motion.waypoints.size();
    out_.motions.push_back(std::move(m));
  }

  // Pick, grasp, place and transfers.
  Outcome Simple() {
    const int o = ObjectArg(b_.object_arg);
    if (o < 0) return Fail(StageOf(b_.motion), failure_);
    std::vector<int> robots;
    if (b_.robot_arg >= 0) {
      const int r = RobotArg(b_.robot_arg);
      if (r < 0) return Fail(StageOf(b_.motion), failure_, -1, o);
      robots.push_back(r);
    } else if (Holder(o) >= 0) {
      robots.push_back(Holder(o));
    } else {
      for (int r = 0; r < world_.num_robots(); ++r) robots.push_back(r);
    }
    std::optional<Pose> X_to;
    std::string to;
    if (b_.location_arg >= 0) {
      to = Arg(b_.location_arg);
      const LocationSpec* l = scene_.FindLocation(to);
      if (!l) return Fail(StageOf(b_.motion), "'" + to + "' is not a placement location", -1, o);
      X_to = l->X_WL;
    }
    const bool place = b_.motion == M::kPlace;
    const bool transfer = b_.motion == M::kTransfer || b_.motion == M::kTransferUpright;
    if ((place || transfer) && !X_to)
      return Fail(StageOf(b_.motion), "the binding names no destination", -1, o);
    const MotionStage stage = place      ? MotionStage::kPlace
                              : transfer ? MotionStage::kTransfer
                                         : MotionStage::kGrasp;
    const std::size_t oi = static_cast<std::size_t>(o);
    MotionResult motion = MakeUnexpected(MotionFailure{});
    for (int r : robots)
      if ((motion = ClearPrimitiveMotion(world_, b_.motion, r, TypeOf(o), state().X_WO[oi], X_to)))
        break;
    if (!motion) {
      // Why (of the first candidate robot), only now: explaining a collision is costly.
      const MotionResult first =
          PrimitiveMotion(world_, b_.motion, robots.front(), TypeOf(o), state().X_WO[oi], X_to);
      return Fail(stage, "no robot can perform this motion",
                  robots.size() == 1 ? robots.front() : -1, o,
                  first ? CollisionFailure(world_, *first, "the motion") : first.error());
    }
    const int robot = motion->robot;
    out_.robot = robot;
    if (place && Holder(o) != robot)
      return Fail(stage, "places " + NameOf(o) + " which the robot does not hold", robot, o);

    ActionMotion am;
    am.object = o;
    am.release = to.empty() ? NamedPlace{} : NamedPlace{to, std::nullopt};
    am.end = b_.motion == M::kGrasp ? NamedPlace{} : Home(robot);
    // A drop lets go of the object where the robot ends: the executor names that place.
    if (b_.drop)
      am.end = {NameOf(o) + "@removed",
                world_.ToolPose(robot, motion->waypoints.back()).translation()};
    am.drop = b_.drop;
    am.skip = {o};
    am.motion = std::move(*motion);
    const Motion& m = am.motion;
    GeometricState& s = state();
    if (place) {
      s.held[oi].reset();
      s.MoveObject(o, *X_to);
    } else if (transfer) {
      // Where the object really lands: the tool pose at the last held waypoint.
      if (const std::size_t last = AfterLastHeld(m); last > 0)
        s.MoveObject(o, world_.ToolPose(robot, m.waypoints[last]) * m.held[last - 1]->X_TO);
      s.held[oi].reset();
    } else {
      const std::size_t last = AfterLastHeld(m);
      const Pose X_TO = last > 0
                            ? m.held[last - 1]->X_TO
                            : world_.ToolPose(robot, m.waypoints.back()).inverse() * s.X_WO[oi];
      s.held[oi] = Attachment{robot, X_TO};
    }
    if (b_.drop) {
      s.held[oi].reset();
      s.removed[oi] = true;
    }
    Add(std::move(am));
    return std::move(out_);
  }

  // Return and single-arm assembly: the holding robot lets go of the object at its
  // initial pose or inside the parent.
  Outcome OneArmRelease() {
    const int o = ObjectArg(b_.object_arg);
    if (o < 0) return Fail(StageOf(b_.motion), failure_);
    const bool assemble = b_.motion == M::kAssemble;
    const MotionStage stage = assemble ? MotionStage::kAssemble : MotionStage::kPlace;
    int r = Holder(o);
    if (b_.robot_arg >= 0) {
      r = RobotArg(b_.robot_arg);
      if (r < 0) return Fail(stage, failure_, -1, o);
    }
    if (r < 0 || Holder(o) != r) return Fail(stage, "the robot does not hold " + NameOf(o), r, o);
    out_.robot = r;
    GeometricState& s = state();
    ActionMotion am;
    am.object = o;
    am.end = Home(r);
    am.skip = {o};
    MotionResult m = MakeUnexpected(MotionFailure{});
    Pose X_to = scene_.objects[static_cast<std::size_t>(o)].X_WO;
    int p = -1;
    if (!assemble) {
      m = PlaceMotion(world_, r, TypeOf(o), X_to);
      if (m && MotionCollides(world_, *m, MotionCheckRequest::Environment()))
        m = MakeUnexpected(CollisionFailure(world_, *m, "the return"));
      am.release = StartOf(o);
    } else {
      p = ObjectArg(b_.parent_arg);
      if (p < 0) return Fail(stage, failure_, r, o);
      const AssemblySpec* spec = scene_.FindAssembly(TypeOf(p), TypeOf(o));
      if (!spec)
        return Fail(stage, "the scene has no assembly of " + NameOf(o) + " into " + NameOf(p), r,
                    o);
      m = AssembleMotion(world_, r, TypeOf(o), TypeOf(p), s.X_WO[static_cast<std::size_t>(p)]);
      X_to = s.X_WO[static_cast<std::size_t>(p)] * spec->X_PC;
      am.release = {NameOf(o) + "@" + NameOf(p), X_to.translation()};
      am.assemble_into = p;
      am.assembled_offset = X_to.translation() - s.X_WO[static_cast<std::size_t>(p)].translation();
      am.skip.push_back(p);
      am.links_clear_of = p;
    }
    if (!m) return Fail(stage, "no motion for this action", r, o, m.error());
    am.motion = std::move(*m);
    s.held[static_cast<std::size_t>(o)].reset();
    s.MoveObject(o, X_to);
    if (p >= 0) s.parent[static_cast<std::size_t>(o)] = p;
    Add(std::move(am));
    return std::move(out_);
  }

  // The holder presents the parent at the assembly site, the inserter places the child in
  // it, and the holder returns home along its presenting motion reversed (the same
  // certified waypoints: every binding action starts and ends at home).
  Outcome Bimanual() {
    const int o = ObjectArg(b_.object_arg);
    if (o < 0) return Fail(StageOf(b_.motion), failure_);
    const int r1 = RobotArg(b_.robot_arg);
    if (r1 < 0) return Fail(MotionStage::kAssemble, failure_, -1, o);
    const int r2 = RobotArg(b_.robot2_arg);
    if (r2 < 0) return Fail(MotionStage::kAssemble, failure_, r1, o);
    out_.robot = r1;
    if (r1 == r2) return Fail(MotionStage::kAssemble, "both robots are the same", r1, o);
    const int p = ObjectArg(b_.parent_arg);
    if (p < 0) return Fail(MotionStage::kAssemble, failure_, r1, o);
    if (Holder(p) != r1 || Holder(o) != r2)
      return Fail(MotionStage::kAssemble,
                  "the robots do not hold " + NameOf(p) + " and " + NameOf(o), r1, o);
    const auto bm = PlanBimanualAssembly(world_, r1, TypeOf(p), r2, TypeOf(o));
    const AssemblySpec* spec = scene_.FindAssembly(TypeOf(p), TypeOf(o));
    if (!bm) return Fail(MotionStage::kAssemble, "no bimanual assembly motion", r1, o, bm.error());
    if (!spec)
      return Fail(MotionStage::kAssemble,
                  "the scene has no assembly of " + NameOf(o) + " into " + NameOf(p), r1, o);
    const Pose X_child = bm->X_site * spec->X_PC;

    ActionMotion present;
    present.motion = bm->present;
    present.object = p;
    present.end = {spec->site, std::nullopt};
    present.skip = {p, o};
    ActionMotion insert;
    insert.motion = bm->insert;
    insert.object = o;
    insert.release = {NameOf(o) + "@" + NameOf(p), X_child.translation()};
    insert.end = Home(r2);
    insert.assemble_into = p;
    insert.assembled_offset = X_child.translation() - bm->X_site.translation();
    insert.skip = {o, p};
    insert.robot_at = RobotAt{r1, bm->present.waypoints.back(), bm->present.held.back()};
    ActionMotion back;
    back.motion = Reversed(bm->present);
    back.object = p;
    back.end = Home(r1);
    back.skip = {p, o};
    back.replayed = false;
    Add(std::move(present));
    Add(std::move(insert));
    Add(std::move(back), /*counted=*/false);

    GeometricState& s = state();
    s.MoveObject(p, bm->X_site);
    s.held[static_cast<std::size_t>(o)].reset();
    s.parent[static_cast<std::size_t>(o)] = p;
    s.MoveObject(o, X_child);
    return std::move(out_);
  }

  // In the order the World checked it: the giver presents, the taker approaches and grips
  // (taking the object over), the giver retreats free, the taker lifts home holding it.
  Outcome Handover() {
    const int o = ObjectArg(b_.object_arg);
    if (o < 0) return Fail(StageOf(b_.motion), failure_);
    const int r1 = RobotArg(b_.robot_arg);
    if (r1 < 0) return Fail(MotionStage::kHandover, failure_, -1, o);
    const int r2 = RobotArg(b_.robot2_arg);
    if (r2 < 0) return Fail(MotionStage::kHandover, failure_, r1, o);
    out_.robot = r1;
    if (r1 == r2) return Fail(MotionStage::kHandover, "both robots are the same", r1, o);
    if (Holder(o) != r1)
      return Fail(MotionStage::kHandover, "the giving robot does not hold " + NameOf(o), r1, o);
    const auto h = PlanHandover(world_, r1, TypeOf(o), r2);
    if (!h) return Fail(MotionStage::kHandover, "no handover motion", r1, o, h.error());
    std::size_t grasp = 0;  // the taker's first held segment: its approach ends there
    while (grasp < h->take.held.size() && !h->take.held[grasp]) ++grasp;
    if (grasp == 0 || grasp >= h->take.held.size())
      return Fail(MotionStage::kHandover, "the handover's take has no approach before its grasp",
                  r1, o);
    Motion approach = h->take, lift = h->take;
    approach.waypoints.resize(grasp + 1);
    approach.held.resize(grasp);
    approach.support.resize(grasp);
    const auto at = static_cast<std::ptrdiff_t>(grasp);
    lift.waypoints.erase(lift.waypoints.begin(), lift.waypoints.begin() + at);
    lift.held.erase(lift.held.begin(), lift.held.begin() + at);
    lift.support.erase(lift.support.begin(), lift.support.begin() + at);
    const NamedPlace handover{NameOf(o) + "@handover", h->X_WO.translation()};

    ActionMotion present;
    present.motion = h->present;
    present.object = o;
    present.end = handover;
    present.skip = {o};
    ActionMotion take;
    take.motion = std::move(approach);
    take.object = o;
    take.end = {handover.name, std::nullopt};
    take.grip_after = true;
    take.skip = {o};
    take.robot_at = RobotAt{r1, h->present.waypoints.back(), std::nullopt};
    ActionMotion release;
    release.motion = h->release;
    release.object = o;
    release.end = Home(r1);
    release.skip = {o};
    release.robot_at = RobotAt{r2, take.motion.waypoints.back(), std::nullopt};
    ActionMotion up;
    up.motion = std::move(lift);
    up.object = o;
    up.end = Home(r2);
    up.skip = {o};
    const std::size_t lifted = AfterLastHeld(up.motion);
    const Pose X_TO = lifted > 0 ? up.motion.held[lifted - 1]->X_TO : Pose::Identity();
    out_.waypoints +=
        h->present.waypoints.size() + h->take.waypoints.size() + h->release.waypoints.size();
    out_.motions.push_back(std::move(present));
    out_.motions.push_back(std::move(take));
    out_.motions.push_back(std::move(release));
    out_.motions.push_back(std::move(up));

    GeometricState& s = state();
    s.held[static_cast<std::size_t>(o)] = Attachment{r2, X_TO};
    s.MoveObject(o, h->X_WO);
    return std::move(out_);
  }

  const World& world_;
  const Scene& scene_;
  const ActionBindingSpec& b_;
  std::span<const std::string> args_;
  ActionOutcome out_;
  std::string failure_;
};

}  // namespace

MotionResult PrimitiveMotion(const World& world, ActionBindingSpec::Motion primitive, int r,
                             const std::string& type, const Pose& X_WO,
                             const std::optional<Pose>& X_to) {
  MotionFailure none;
  none.message = "no one-robot motion primitive for this binding";
  switch (primitive) {
    case M::kPick:
      return PickMotion(world, r, type, X_WO);
    case M::kGrasp:
      return GraspMotion(world, r, type, X_WO);
    case M::kPlace:
      return PlaceMotion(world, r, type, X_to ? *X_to : X_WO);
    case M::kTransfer:
    case M::kTransferUpright:
      if (!X_to) return MakeUnexpected(none);
      return TransferMotion(
          world, r, type, X_WO, *X_to,
          primitive == M::kTransfer ? TransferMode::kJoint : TransferMode::kUpright);
    case M::kNone:
    case M::kReturn:
    case M::kAssemble:
    case M::kAssembleBimanual:
    case M::kHandover:
      break;
  }
  return MakeUnexpected(none);
}

MotionResult ClearPrimitiveMotion(const World& world, ActionBindingSpec::Motion primitive, int r,
                                  const std::string& type, const Pose& X_WO,
                                  const std::optional<Pose>& X_to,
                                  std::optional<Motion>* collided) {
  MotionResult m = PrimitiveMotion(world, primitive, r, type, X_WO, X_to);
  if (m && MotionCollides(world, *m, MotionCheckRequest::Environment())) {
    MotionFailure f;
    f.stage = StageOf(primitive);
    f.kind = MotionFailure::Kind::kCollision;
    f.robot = world.scene().robots[static_cast<std::size_t>(r)].name;
    f.object = type;
    f.message =
        "the motion of robot " + f.robot + " collides with a static obstacle or another robot";
    if (collided) *collided = std::move(*m);
    return MakeUnexpected(std::move(f));
  }
  return m;
}

MotionStage StageOf(ActionBindingSpec::Motion motion) {
  switch (motion) {
    case M::kPick:
    case M::kGrasp:
      return MotionStage::kGrasp;
    case M::kPlace:
    case M::kReturn:
      return MotionStage::kPlace;
    case M::kTransfer:
    case M::kTransferUpright:
      return MotionStage::kTransfer;
    case M::kAssemble:
    case M::kAssembleBimanual:
      return MotionStage::kAssemble;
    case M::kHandover:
      return MotionStage::kHandover;
    case M::kNone:
      break;
  }
  return MotionStage::kUnknown;
}

Expected<ActionOutcome, ActionFailure> ActionMotions(const World& world,
                                                     const GeometricState& state,
                                                     const ActionBindingSpec& binding,
                                                     std::span<const std::string> args) {
  return Semantics(world, state, binding, args).Run();
}

std::string ExactActionMotionHit(const World& world, const GeometricState& s,
                                 const ActionMotion& am) {
  const Motion& m = am.motion;
  if (MotionCollides(world, m, MotionCheckRequest::Environment().Exact()))
    return "the motion collides with a static obstacle or another robot (exact replay)";
  const auto& objects = world.scene().objects;
  std::vector<int> roots;
  for (int o : am.skip) roots.push_back(s.AssemblyRoot(o));
  for (int o = 0; o < static_cast<int>(objects.size()); ++o) {
    const std::size_t oi = static_cast<std::size_t>(o);
    const int root = s.AssemblyRoot(o);
    if (s.removed[oi] || s.held[static_cast<std::size_t>(root)] ||
        std::find(roots.begin(), roots.end(), root) != roots.end())
      continue;
    if (MotionCollides(world, m, MotionCheckRequest::Object(objects[oi].type, s.X_WO[oi]).Exact()))
      return "the motion collides with object " + objects[oi].name + " (exact replay)";
  }
  if (am.links_clear_of >= 0) {
    const std::size_t p = static_cast<std::size_t>(am.links_clear_of);
    if (MotionCollides(world, m,
                       MotionCheckRequest::ObjectLinks(objects[p].type, s.X_WO[p]).Exact()))
      return "the robot collides with " + objects[p].name + " (exact replay)";
  }
  if (am.robot_at && MotionCollides(world, m,
                                    MotionCheckRequest::RobotAt(am.robot_at->robot, am.robot_at->q,
                                                                am.robot_at->held)
                                        .Exact()))
    return "the motion collides with robot " +
           world.scene().robots[static_cast<std::size_t>(am.robot_at->robot)].name +
           " where it stands (exact replay)";
  return {};
}

}  // namespace kaboum::tamp
