#include "kaboum/tamp/externs.h"

#include <initializer_list>
#include <map>
#include <mutex>
#include <set>

#include "kaboum/common/error.h"
#include "kaboum/tamp/action_motions.h"
#include "kaboum/tamp/query_context.h"

namespace kaboum::tamp {
namespace {

using Args = std::span<const std::string>;

using M = ActionBindingSpec::Motion;
using Found = std::vector<RecordedFailure>;

// A failure of the World's motion primitives for object `name`, as recorded.
RecordedFailure Of(MotionFailure f, const std::string& name) {
  f.object = name;
  return {std::move(f), std::nullopt, {}};
}

// A motion that collides with `what`, to be explained when the record is read.
RecordedFailure Collided(const World& world, Motion m, MotionStage stage, const std::string& name,
                         std::vector<std::pair<std::string, PlacedObject>> objects = {}) {
  MotionFailure f;
  f.stage = stage;
  f.kind = MotionFailure::Kind::kCollision;
  f.robot = world.scene().robots[static_cast<std::size_t>(m.robot)].name;
  f.object = name;
  f.message = "the motion of robot " + f.robot + " collides";
  return {std::move(f), std::move(m), std::move(objects)};
}

// Each procedure answers a call and, where the answer says a motion cannot be made, adds
// why to `found` (the request's failure record, QueryContext::failures, when it has one).
class Library {
 public:
  explicit Library(std::shared_ptr<const World> world) : world_(std::move(world)) {}

  const World& world() const { return *world_; }

  bool IsRobot(const std::string& n) const { return world_->FindRobot(n) >= 0; }
  bool IsObject(const std::string& n) const { return world_->scene().FindObject(n) != nullptr; }
  bool IsLocation(const std::string& n) const { return world_->scene().FindLocation(n) != nullptr; }
  bool IsRegion(const std::string& n) const { return world_->scene().FindRegion(n) != nullptr; }

  [[noreturn]] void Bad(const char* proc, Args args, std::size_t i, const char* expected) const {
    std::string call = std::string(proc) + "(";
    for (std::size_t k = 0; k < args.size(); ++k) call += (k ? ", " : "") + args[k];
    call += ")";
    throw InvalidArgument("extern " + call + ": argument " + std::to_string(i + 1) + " '" +
                          (i < args.size() ? args[i] : std::string()) + "' is not " + expected +
                          " of scene " + world_->scene().source.string());
  }
  [[noreturn]] void BadArity(const char* proc, Args args, const char* expected) const {
    throw InvalidArgument("extern " + std::string(proc) + ": got " + std::to_string(args.size()) +
                          " arguments, expected " + expected);
  }

  int Robot(const char* proc, Args a, std::size_t i) const {
    const int r = world_->FindRobot(a[i]);
    if (r < 0) Bad(proc, a, i, "a robot");
    return r;
  }
  const ObjectSpec& Object(const char* proc, Args a, std::size_t i) const {
    const ObjectSpec* o = world_->scene().FindObject(a[i]);
    if (!o) Bad(proc, a, i, "an object");
    return *o;
  }
  // A location's placement pose; nullopt for a region name (objects are not placed at
  // regions, they are placed at locations inside them).
  std::optional<Pose> Location(const char* proc, Args a, std::size_t i) const {
    if (const LocationSpec* l = world_->scene().FindLocation(a[i])) return l->X_WL;
    if (IsRegion(a[i])) return std::nullopt;
    Bad(proc, a, i, "a location or region");
  }

  std::set<std::string> GraspedTypes(int r) const {
    std::set<std::string> types;
    for (const auto& g : world_->scene().robots[r].grasps) types.insert(g.object_type);
    return types;
  }

  // The robot choice of the action-semantics core (action_motions.h): a motion exists and
  // is clear of the environment. Otherwise why, for object `name`, goes to `found`.
  bool Clear(M primitive, int r, const std::string& type, const Pose& X, const std::string& name,
             Found* found, const std::optional<Pose>& X_to = std::nullopt) const {
    std::optional<Motion> collided;
    const MotionResult m =
        ClearPrimitiveMotion(*world_, primitive, r, type, X, X_to, found ? &collided : nullptr);
    if (m) return true;
    if (found)
      found->push_back(collided ? Collided(*world_, std::move(*collided), StageOf(primitive), name)
                                : Of(m.error(), name));
    return false;
  }
  bool CanPick(int r, const std::string& type, const Pose& X, const std::string& name,
               Found* found) const {
    return Clear(M::kPick, r, type, X, name, found);
  }
  bool CanPlace(int r, const std::string& type, const Pose& X, const std::string& name,
                Found* found) const {
    return Clear(M::kPlace, r, type, X, name, found, X);
  }
  // The first robot that can pick (or grasp) `o` at its initial pose, or -1 (and each
  // robot's reason in `found`).
  int FirstRobot(const ObjectSpec& o, M primitive, Found* found) const {
    Found why;
    for (int r = 0; r < world_->num_robots(); ++r)
      if (Clear(primitive, r, o.type, o.X_WO, o.name, found ? &why : nullptr)) return r;
    if (found) found->insert(found->end(), why.begin(), why.end());
    return -1;
  }
  int Picker(const ObjectSpec& o, Found* found) const { return FirstRobot(o, M::kPick, found); }
  int Grasper(const ObjectSpec& o, Found* found) const { return FirstRobot(o, M::kGrasp, found); }

  bool IsReachable(Args a, Found* found) const {
    constexpr const char* p = "isReachable";
    if (a.size() == 2) {
      const std::size_t ri = IsRobot(a[0]) ? 0 : 1;
      const std::size_t xi = 1 - ri;
      const int r = Robot(p, a, ri);
      if (IsObject(a[xi])) {
        const ObjectSpec& o = Object(p, a, xi);
        return CanPick(r, o.type, o.X_WO, o.name, found);
      }
      const auto X = Location(p, a, xi);
      if (!X) return false;
      // Why: each object type's first failure.
      Found why;
      for (const auto& type : GraspedTypes(r)) {
        Found first;
        Found* f = found ? &first : nullptr;
        if (CanPick(r, type, *X, type, f) && CanPlace(r, type, *X, type, f)) return true;
        why.insert(why.end(), first.begin(), first.end());
      }
      if (found) found->insert(found->end(), why.begin(), why.end());
      return false;
    }
    if (a.size() == 3) {
      const int r = Robot(p, a, 0);
      const ObjectSpec& o = Object(p, a, 1);
      const auto X = Location(p, a, 2);
      return X && CanPick(r, o.type, *X, o.name, found) && CanPlace(r, o.type, *X, o.name, found);
    }
    BadArity(p, a, "2 (location, robot) or 3 (robot, object, location)");
  }

  bool GraspMotionCollides(Args a, Found* found) const {
    constexpr const char* p = "graspMotionCollides";
    if (a.size() == 2) {
      const ObjectSpec& o = Object(p, a, 0);
      const ObjectSpec& other = Object(p, a, 1);
      const int r = Picker(o, found);
      if (r < 0) return true;
      if (o.name == other.name) return false;
      return tamp::MotionCollides(*world_, *PickMotion(*world_, r, o.type, o.X_WO),
                                  MotionCheckRequest::Object(other.type, other.X_WO));
    }
    if (a.size() == 5) return MotionCollides(p, a, /*place=*/false, found);
    BadArity(p, a, "2 (object, object) or 5 (location, robot, object, object, location)");
  }

  bool MotionCollides(const char* p, Args a, bool place, Found* found) const {
    if (a.size() != 5) BadArity(p, a, "5 (location, robot, object, object, location)");
    const auto X = Location(p, a, 0);
    const int r = Robot(p, a, 1);
    const ObjectSpec& o = Object(p, a, 2);
    const ObjectSpec& other = Object(p, a, 3);
    const auto X_other = Location(p, a, 4);
    if (o.name == other.name || !X_other) return false;
    if (!X) return true;
    const auto m = place ? PlaceMotion(*world_, r, o.type, *X) : PickMotion(*world_, r, o.type, *X);
    if (!m) {
      if (found) found->push_back(Of(m.error(), o.name));
      return true;
    }
    return tamp::MotionCollides(*world_, *m, MotionCheckRequest::Object(other.type, *X_other));
  }

  bool Includes(Args a, Found* /*found*/) const {
    constexpr const char* p = "includes";
    if (a.size() != 2 && a.size() != 3)
      BadArity(p, a, "2 (region, location) or 3 (region, object, location)");
    const RegionSpec* region = world_->scene().FindRegion(a[0]);
    if (!region) {
      if (IsLocation(a[0])) return false;  // a location is a pose, it includes nothing
      Bad(p, a, 0, "a region");
    }
    const auto X = Location(p, a, a.size() - 1);
    if (!X) return false;
    if (a.size() == 3) return tamp::Includes(*world_, *region, Object(p, a, 1).type, *X);
    std::set<std::string> types;
    for (int r = 0; r < world_->num_robots(); ++r)
      for (const auto& t : GraspedTypes(r)) types.insert(t);
    if (types.empty()) return false;
    for (const auto& t : types)
      if (!tamp::Includes(*world_, *region, t, *X)) return false;
    return true;
  }

  std::optional<Motion> Transfer(const char* p, Args a, TransferMode mode, Found* found) const {
    const ObjectSpec& o = Object(p, a, 0);
    const auto X = Location(p, a, 1);
    if (!X) return std::nullopt;
    const int r = Grasper(o, found);
    if (r < 0) return std::nullopt;
    auto m = TransferMotion(*world_, r, o.type, o.X_WO, *X, mode);
    if (!m) {
      if (found) found->push_back(Of(m.error(), o.name));
      return std::nullopt;
    }
    return std::move(*m);
  }

  bool CanTransfer(Args a, TransferMode mode, Found* found) const {
    const char* p = mode == TransferMode::kJoint ? "canTransfer" : "canTransferUpright";
    if (a.size() != 2) BadArity(p, a, "2 (object, location)");
    auto m = Transfer(p, a, mode, found);
    if (!m) return false;
    if (!tamp::MotionCollides(*world_, *m, MotionCheckRequest::Environment())) return true;
    if (found) found->push_back(Collided(*world_, std::move(*m), MotionStage::kTransfer, a[0]));
    return false;
  }

  bool TransferCollides(Args a, TransferMode mode, Found* found) const {
    const char* p = mode == TransferMode::kJoint ? "transferCollides" : "transferUprightCollides";
    if (a.size() != 3 && a.size() != 4)
      BadArity(p, a, "3 (object, location, object) or 4 (object, location, object, location)");
    const ObjectSpec& other = Object(p, a, 2);
    if (other.name == a[0]) return false;
    Pose X_other = other.X_WO;
    if (a.size() == 4) {
      const auto X = Location(p, a, 3);
      if (!X) return false;
      X_other = *X;
    }
    const auto m = Transfer(p, a, mode, found);
    if (!m) return true;
    return tamp::MotionCollides(*world_, *m, MotionCheckRequest::Object(other.type, X_other));
  }

  // The first scene object (at its initial pose) other than those in `skip` that `m` hits,
  // or null.
  const ObjectSpec* HitsOtherObjects(const Motion& m,
                                     std::initializer_list<const ObjectSpec*> skip) const {
    for (const auto& o : world_->scene().objects) {
      bool skipped = false;
      for (const ObjectSpec* s : skip) skipped = skipped || s->name == o.name;
      if (!skipped && tamp::MotionCollides(*world_, m, MotionCheckRequest::Object(o.type, o.X_WO)))
        return &o;
    }
    return nullptr;
  }
  // Whether `m` hits another object; if so, the collision goes to `found`.
  bool Hits(const Motion& m, MotionStage stage, const ObjectSpec& moved,
            std::initializer_list<const ObjectSpec*> skip, Found* found) const {
    const ObjectSpec* hit = HitsOtherObjects(m, skip);
    if (hit && found)
      found->push_back(
          Collided(*world_, m, stage, moved.name, {{hit->name, {hit->type, hit->X_WO}}}));
    return hit != nullptr;
  }

  bool CanAssemble(Args a, Found* found) const {
    constexpr const char* p = "canAssemble";
    if (a.size() != 3) BadArity(p, a, "3 (robot, child object, parent object)");
    const int r = Robot(p, a, 0);
    const ObjectSpec& child = Object(p, a, 1);
    const ObjectSpec& parent = Object(p, a, 2);
    if (child.name == parent.name) return false;
    const auto m = AssembleMotion(*world_, r, child.type, parent.type, parent.X_WO);
    if (!m) {
      if (found) found->push_back(Of(m.error(), child.name));
      return false;
    }
    return !Hits(*m, MotionStage::kAssemble, child, {&child, &parent}, found);
  }

  bool CanAssembleBimanual(Args a, Found* found) const {
    constexpr const char* p = "canAssembleBimanual";
    if (a.size() != 4)
      BadArity(p, a, "4 (holding robot, parent object, inserting robot, child object)");
    const int holder = Robot(p, a, 0);
    const ObjectSpec& parent = Object(p, a, 1);
    const int inserter = Robot(p, a, 2);
    const ObjectSpec& child = Object(p, a, 3);
    if (holder == inserter || child.name == parent.name) return false;
    const auto b = PlanBimanualAssembly(*world_, holder, parent.type, inserter, child.type);
    if (!b) {
      if (found) found->push_back(Of(b.error(), child.name));
      return false;
    }
    return !Hits(b->present, MotionStage::kPresent, parent, {&child, &parent}, found) &&
           !Hits(b->insert, MotionStage::kAssemble, child, {&child, &parent}, found);
  }

  bool CanHandover(Args a, Found* found) const {
    constexpr const char* p = "canHandover";
    if (a.size() != 3) BadArity(p, a, "3 (giving robot, object, taking robot)");
    const int giver = Robot(p, a, 0);
    const ObjectSpec& o = Object(p, a, 1);
    const int taker = Robot(p, a, 2);
    if (giver == taker) return false;
    const auto h = PlanHandover(*world_, giver, o.type, taker);
    if (!h) {
      if (found) found->push_back(Of(h.error(), o.name));
      return false;
    }
    return !Hits(h->present, MotionStage::kPresent, o, {&o}, found) &&
           !Hits(h->take, MotionStage::kHandover, o, {&o}, found) &&
           !Hits(h->release, MotionStage::kHandover, o, {&o}, found);
  }

 private:
  std::shared_ptr<const World> world_;
};

// One generic extern: its procedure, and the answer that may mean a motion cannot be made
// (what a cached answer must be for the failure record to ask again; none: never).
struct Procedure {
  const char* name;
  bool (*answer)(const Library&, Args, Found*);
  std::optional<bool> failure_answer;
};

const std::vector<Procedure>& Procedures() {
  static const std::vector<Procedure> kProcedures = {
      {"isReachable", [](const Library& l, Args a, Found* f) { return l.IsReachable(a, f); },
       false},
      {"graspMotionCollides",
       [](const Library& l, Args a, Found* f) { return l.GraspMotionCollides(a, f); }, true},
      {"placeMotionCollides",
       [](const Library& l, Args a, Found* f) {
         return l.MotionCollides("placeMotionCollides", a, true, f);
       },
       true},
      {"includes", [](const Library& l, Args a, Found* f) { return l.Includes(a, f); },
       std::nullopt},
      {"canTransfer",
       [](const Library& l, Args a, Found* f) { return l.CanTransfer(a, TransferMode::kJoint, f); },
       false},
      {"canTransferUpright",
       [](const Library& l, Args a, Found* f) {
         return l.CanTransfer(a, TransferMode::kUpright, f);
       },
       false},
      {"transferCollides",
       [](const Library& l, Args a, Found* f) {
         return l.TransferCollides(a, TransferMode::kJoint, f);
       },
       true},
      {"transferUprightCollides",
       [](const Library& l, Args a, Found* f) {
         return l.TransferCollides(a, TransferMode::kUpright, f);
       },
       true},
      // The language has no overloading: the 4-argument forms get their own names.
      {"transferCollidesAt",
       [](const Library& l, Args a, Found* f) {
         return l.TransferCollides(a, TransferMode::kJoint, f);
       },
       true},
      {"transferUprightCollidesAt",
       [](const Library& l, Args a, Found* f) {
         return l.TransferCollides(a, TransferMode::kUpright, f);
       },
       true},
      {"canAssemble", [](const Library& l, Args a, Found* f) { return l.CanAssemble(a, f); },
       false},
      {"canAssembleBimanual",
       [](const Library& l, Args a, Found* f) { return l.CanAssembleBimanual(a, f); }, false},
      {"canHandover", [](const Library& l, Args a, Found* f) { return l.CanHandover(a, f); },
       false},
  };
  return kProcedures;
}

// Answers name(args) and records what it finds into the World's request context, if any.
bool Answer(const Library& lib, const Procedure& proc, Args args) {
  QueryContext* context = lib.world().context();
  if (!context || !proc.failure_answer) return proc.answer(lib, args, nullptr);
  Found found;
  const bool answer = proc.answer(lib, args, &found);
  if (!found.empty()) context->failures.Add(proc.name, args, std::move(found));
  return answer;
}

// One state map per World, alive as long as the World: registries bound to the same World
// (e.g. one per request, sharing one extern* cache) must agree on what each symbol means.
std::shared_ptr<StateMap> StateMapOf(const std::shared_ptr<const World>& world) {
  static std::mutex mutex;
  static std::map<const World*, std::pair<std::weak_ptr<const World>, std::shared_ptr<StateMap>>>
      maps;
  std::lock_guard lock(mutex);
  for (auto it = maps.begin(); it != maps.end();)
    it = it->second.first.expired() ? maps.erase(it) : std::next(it);
  auto& entry = maps[world.get()];
  if (!entry.second) entry = {world, std::make_shared<StateMap>(*world)};
  return entry.second;
}

}  // namespace

const std::vector<std::string>& GenericExternNames() {
  static const std::vector<std::string> kAll = [] {
    std::vector<std::string> all;
    for (const Procedure& p : Procedures()) all.emplace_back(p.name);
    all.insert(all.end(), StateExternNames().begin(), StateExternNames().end());
    return all;
  }();
  return kAll;
}

std::shared_ptr<StateMap> RegisterGenericExterns(planner::ExternRegistry& registry,
                                                 std::shared_ptr<const World> world,
                                                 QueryContext* context) {
  if (!world) throw InvalidArgument("RegisterGenericExterns: world is null");
  auto states = StateMapOf(world);
  // The externs ask through a World bound to the request's context, which keeps the
  // shared World (and so the state map's) alive.
  if (context)
    world = std::shared_ptr<const World>(new World(*world, *context),
                                         [keep = world](const World* w) { delete w; });
  RegisterStateExterns(registry, world, states);
  auto lib = std::make_shared<const Library>(std::move(world));
  // Answers in the extern* cache before this registration were computed by earlier requests
  // (a daemon shares one cache per scene): one that may mean a failure is noted (its call
  // asked again by ResolveExternFailures) when the planner takes it from the cache. A cache
  // that starts empty is only this request's (the offline run): its hits repeat calls the
  // externs answered and recorded, and no hook costs a lookup per hit. (Two requests that
  // start together on an empty shared cache may take each other's answers unnoted: their
  // no-plan explanations then lack those calls' reasons.)
  const bool note_cache_hits = context && registry.cache().size() > 0;
  for (const Procedure& proc : Procedures()) {
    registry.RegisterPredicate(proc.name, [lib, &proc](Args a) { return Answer(*lib, proc, a); });
    if (note_cache_hits && proc.failure_answer)
      registry.SetCacheHitHook(proc.name, [context, &proc](Args a, const planner::ExternValue& v) {
        if (v.kind == planner::ExternValue::Kind::kTruth && v.truth == *proc.failure_answer)
          context->failures.Note(proc.name, a);
      });
  }
  return states;
}

void ResolveExternFailures(const World& world, QueryContext& context) {
  // A World bound to `context` (the same model and cache): the externs record into it.
  const Library lib(std::make_shared<const World>(world, context));
  for (std::size_t i = 0; i < context.failures.calls().size(); ++i) {
    if (context.failures.calls()[i].resolved) continue;
    // Copies: answering adds to the record (which may grow).
    const std::string name = context.failures.calls()[i].name;
    const std::vector<std::string> args = context.failures.calls()[i].args;
    for (const Procedure& proc : Procedures())
      if (name == proc.name) Answer(lib, proc, args);
    context.failures.Add(name, args, {});  // resolved, whatever was found
  }
}

}  // namespace kaboum::tamp
