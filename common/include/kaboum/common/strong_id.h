#pragma once
/// @file
/// Strong integer ids: `ObjectId` and `RobotId` are different types, so passing one where
/// the other is expected does not compile. Ids are dense indices into the owning container.

#include <compare>
#include <cstdint>
#include <functional>
#include <limits>

namespace kaboum {

/// A typed index. `Tag` is any (possibly incomplete) type that names the id's kind.
template <typename Tag, typename Rep = std::uint32_t>
class StrongId {
 public:
  using rep_type = Rep;
  static constexpr Rep kInvalid = std::numeric_limits<Rep>::max();

  constexpr StrongId() = default;
  constexpr explicit StrongId(Rep value) : value_(value) {}

  constexpr Rep value() const { return value_; }
  constexpr bool is_valid() const { return value_ != kInvalid; }
  constexpr auto operator<=>(const StrongId&) const = default;

 private:
  Rep value_ = kInvalid;
};

struct ObjectIdTag;
struct RobotIdTag;
struct LinkIdTag;
struct MeshIdTag;
/// An object of a scene (a rigid body with a symbolic name).
using ObjectId = StrongId<ObjectIdTag>;
/// A robot of a scene.
using RobotId = StrongId<RobotIdTag>;
/// A link of one robot's kinematic tree.
using LinkId = StrongId<LinkIdTag>;
/// A preprocessed mesh in a scene store.
using MeshId = StrongId<MeshIdTag>;

}  // namespace kaboum

template <typename Tag, typename Rep>
struct std::hash<kaboum::StrongId<Tag, Rep>> {
  std::size_t operator()(const kaboum::StrongId<Tag, Rep>& id) const noexcept {
    return std::hash<Rep>{}(id.value());
  }
};
