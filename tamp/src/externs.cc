#include "kaboum/tamp/externs.h"

#include <initializer_list>
#include <map>
#include <mutex>
#include <set>

#include "kaboum/common/error.h"
#include "kaboum/tamp/action_motions.h"

namespace kaboum::tamp {
namespace {

using Args = std::span<const std::string>;

class Library {
 public:
  explicit Library(std::shared_ptr<const World> world) : world_(std::move(world)) {}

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
  // is clear of the environment.
  bool CanPick(int r, const std::string& type, const Pose& X) const {
    return ClearPrimitiveMotion(*world_, ActionBindingSpec::Motion::kPick, r, type, X).has_value();
  }
  bool CanPlace(int r, const std::string& type, const Pose& X) const {
    return ClearPrimitiveMotion(*world_, ActionBindingSpec::Motion::kPlace, r, type, X, X)
        .has_value();
  }
  // The first robot that can pick (or grasp) `o` at its initial pose, or -1.
  int FirstRobot(const ObjectSpec& o, ActionBindingSpec::Motion primitive) const {
    for (int r = 0; r < world_->num_robots(); ++r)
      if (ClearPrimitiveMotion(*world_, primitive, r, o.type, o.X_WO)) return r;
    return -1;
  }
  int Picker(const ObjectSpec& o) const { return FirstRobot(o, ActionBindingSpec::Motion::kPick); }
  int Grasper(const ObjectSpec& o) const {
    return FirstRobot(o, ActionBindingSpec::Motion::kGrasp);
  }

  bool IsReachable(Args a) const {
    constexpr const char* p = "isReachable";
    if (a.size() == 2) {
      const std::size_t ri = IsRobot(a[0]) ? 0 : 1;
      const std::size_t xi = 1 - ri;
      const int r = Robot(p, a, ri);
      if (IsObject(a[xi])) {
        const ObjectSpec& o = Object(p, a, xi);
        return CanPick(r, o.type, o.X_WO);
      }
      const auto X = Location(p, a, xi);
      if (!X) return false;
      for (const auto& type : GraspedTypes(r))
        if (CanPick(r, type, *X) && CanPlace(r, type, *X)) return true;
      return false;
    }
    if (a.size() == 3) {
      const int r = Robot(p, a, 0);
      const ObjectSpec& o = Object(p, a, 1);
      const auto X = Location(p, a, 2);
      return X && CanPick(r, o.type, *X) && CanPlace(r, o.type, *X);
    }
    BadArity(p, a, "2 (location, robot) or 3 (robot, object, location)");
  }

  bool GraspMotionCollides(Args a) const {
    constexpr const char* p = "graspMotionCollides";
    if (a.size() == 2) {
      const ObjectSpec& o = Object(p, a, 0);
      const ObjectSpec& other = Object(p, a, 1);
      const int r = Picker(o);
      if (r < 0) return true;
      if (o.name == other.name) return false;
      return tamp::MotionCollides(*world_, *PickMotion(*world_, r, o.type, o.X_WO),
                                  MotionCheckRequest::Object(other.type, other.X_WO));
    }
    if (a.size() == 5) return MotionCollides(p, a, /*place=*/false);
    BadArity(p, a, "2 (object, object) or 5 (location, robot, object, object, location)");
  }

  bool MotionCollides(const char* p, Args a, bool place) const {
    if (a.size() != 5) BadArity(p, a, "5 (location, robot, object, object, location)");
    const auto X = Location(p, a, 0);
    const int r = Robot(p, a, 1);
    const ObjectSpec& o = Object(p, a, 2);
    const ObjectSpec& other = Object(p, a, 3);
    const auto X_other = Location(p, a, 4);
    if (o.name == other.name || !X_other) return false;
    if (!X) return true;
    const auto m = place ? PlaceMotion(*world_, r, o.type, *X) : PickMotion(*world_, r, o.type, *X);
    if (!m) return true;
    return tamp::MotionCollides(*world_, *m, MotionCheckRequest::Object(other.type, *X_other));
  }

  bool Includes(Args a) const {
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

  std::optional<Motion> Transfer(const char* p, Args a, TransferMode mode) const {
    const ObjectSpec& o = Object(p, a, 0);
    const auto X = Location(p, a, 1);
    if (!X) return std::nullopt;
    const int r = Grasper(o);
    if (r < 0) return std::nullopt;
    auto m = TransferMotion(*world_, r, o.type, o.X_WO, *X, mode);
    if (!m) return std::nullopt;
    return std::move(*m);
  }

  bool CanTransfer(Args a, TransferMode mode) const {
    const char* p = mode == TransferMode::kJoint ? "canTransfer" : "canTransferUpright";
    if (a.size() != 2) BadArity(p, a, "2 (object, location)");
    const auto m = Transfer(p, a, mode);
    return m && !tamp::MotionCollides(*world_, *m, MotionCheckRequest::Environment());
  }

  bool TransferCollides(Args a, TransferMode mode) const {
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
    const auto m = Transfer(p, a, mode);
    if (!m) return true;
    return tamp::MotionCollides(*world_, *m, MotionCheckRequest::Object(other.type, X_other));
  }

  // Whether `m` hits any scene object (at its initial pose) other than those in `skip`.
  bool HitsOtherObjects(const Motion& m, std::initializer_list<const ObjectSpec*> skip) const {
    for (const auto& o : world_->scene().objects) {
      bool skipped = false;
      for (const ObjectSpec* s : skip) skipped = skipped || s->name == o.name;
      if (!skipped && tamp::MotionCollides(*world_, m, MotionCheckRequest::Object(o.type, o.X_WO)))
        return true;
    }
    return false;
  }

  bool CanAssemble(Args a) const {
    constexpr const char* p = "canAssemble";
    if (a.size() != 3) BadArity(p, a, "3 (robot, child object, parent object)");
    const int r = Robot(p, a, 0);
    const ObjectSpec& child = Object(p, a, 1);
    const ObjectSpec& parent = Object(p, a, 2);
    if (child.name == parent.name) return false;
    const auto m = AssembleMotion(*world_, r, child.type, parent.type, parent.X_WO);
    return m && !HitsOtherObjects(*m, {&child, &parent});
  }

  bool CanAssembleBimanual(Args a) const {
    constexpr const char* p = "canAssembleBimanual";
    if (a.size() != 4)
      BadArity(p, a, "4 (holding robot, parent object, inserting robot, child object)");
    const int holder = Robot(p, a, 0);
    const ObjectSpec& parent = Object(p, a, 1);
    const int inserter = Robot(p, a, 2);
    const ObjectSpec& child = Object(p, a, 3);
    if (holder == inserter || child.name == parent.name) return false;
    const auto b = PlanBimanualAssembly(*world_, holder, parent.type, inserter, child.type);
    return b && !HitsOtherObjects(b->present, {&child, &parent}) &&
           !HitsOtherObjects(b->insert, {&child, &parent});
  }

  bool CanHandover(Args a) const {
    constexpr const char* p = "canHandover";
    if (a.size() != 3) BadArity(p, a, "3 (giving robot, object, taking robot)");
    const int giver = Robot(p, a, 0);
    const ObjectSpec& o = Object(p, a, 1);
    const int taker = Robot(p, a, 2);
    if (giver == taker) return false;
    const auto h = PlanHandover(*world_, giver, o.type, taker);
    return h && !HitsOtherObjects(h->present, {&o}) && !HitsOtherObjects(h->take, {&o}) &&
           !HitsOtherObjects(h->release, {&o});
  }

 private:
  std::shared_ptr<const World> world_;
};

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
  static const std::vector<std::string> kNames = {
      "isReachable",         "graspMotionCollides",
      "placeMotionCollides", "includes",
      "canTransfer",         "canTransferUpright",
      "transferCollides",    "transferUprightCollides",
      "transferCollidesAt",  "transferUprightCollidesAt",
      "canAssemble",         "canAssembleBimanual",
      "canHandover"};
  static const std::vector<std::string> kAll = [] {
    std::vector<std::string> all = kNames;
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
  registry.RegisterPredicate("isReachable", [lib](Args a) { return lib->IsReachable(a); });
  registry.RegisterPredicate("graspMotionCollides",
                             [lib](Args a) { return lib->GraspMotionCollides(a); });
  registry.RegisterPredicate("placeMotionCollides", [lib](Args a) {
    return lib->MotionCollides("placeMotionCollides", a, true);
  });
  registry.RegisterPredicate("includes", [lib](Args a) { return lib->Includes(a); });
  registry.RegisterPredicate("canTransfer",
                             [lib](Args a) { return lib->CanTransfer(a, TransferMode::kJoint); });
  registry.RegisterPredicate("canTransferUpright",
                             [lib](Args a) { return lib->CanTransfer(a, TransferMode::kUpright); });
  registry.RegisterPredicate(
      "transferCollides", [lib](Args a) { return lib->TransferCollides(a, TransferMode::kJoint); });
  registry.RegisterPredicate("transferUprightCollides", [lib](Args a) {
    return lib->TransferCollides(a, TransferMode::kUpright);
  });
  // The language has no overloading: the 4-argument forms get their own names.
  registry.RegisterPredicate("transferCollidesAt", [lib](Args a) {
    return lib->TransferCollides(a, TransferMode::kJoint);
  });
  registry.RegisterPredicate("transferUprightCollidesAt", [lib](Args a) {
    return lib->TransferCollides(a, TransferMode::kUpright);
  });
  registry.RegisterPredicate("canAssemble", [lib](Args a) { return lib->CanAssemble(a); });
  registry.RegisterPredicate("canAssembleBimanual",
                             [lib](Args a) { return lib->CanAssembleBimanual(a); });
  registry.RegisterPredicate("canHandover", [lib](Args a) { return lib->CanHandover(a); });
  return states;
}

}  // namespace kaboum::tamp
