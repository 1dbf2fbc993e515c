#pragma once
/// @file
/// Cross-checks of a scenario before planning: what `kaboum scenario check` reports and
/// what the daemon rejects at submission. Each check returns findings instead of throwing
/// at the first problem, and each finding names the JSON pointer of the value it is about,
/// the value's file:line:column, what is wrong and the change that fixes it:
///
/// | check | finds |
/// |---|---|
/// | unknown_binding | a scene "actions" entry that names no action of the domain (did you mean: a case-insensitive match or the closest name by edit distance) |
/// | missing_binding | a domain action that calls a geometric extern but has no "actions" entry (a motion-free action is fine) |
/// | binding_argument | a binding's argument index beyond the action's parameters |
/// | unknown_extern | a domain extern that is not a generic extern (did you mean) |
/// | extern_arity | a generic extern declared with an arity it does not have |
/// | unreachable_object | an object placed by pose (no "location") that no robot can pick, with the failure's stage and distance |
/// | interpenetration | two objects, or an object and a static obstacle, overlapping by more than kContactTolerance (with the depth) |
/// | home_collision | a robot's home configuration hitting a static obstacle, another robot at home or an object (which link hits which body) |
/// | unreachable_location | a location no robot can reach with any of its grasps (World throws UnreachableLocation; CheckScenario reports it), with the nearest grasp's stage and distance |
/// | region_too_small | a region that cannot contain an object type some robot grasps once trimmed by ε (by how much it must grow, per axis) |
///
/// The geometric checks need a World (the scene's robots loaded); the symbolic ones only
/// the Scene, its text and the parsed domain.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/planner/language.h"
#include "kaboum/tamp/failure.h"
#include "kaboum/tamp/scene.h"

namespace kaboum::tamp {

class World;

/// One problem found by a check.
struct SceneFinding {
  std::string check;       ///< the check's name (the table above)
  std::string pointer;     ///< JSON pointer into scene.json, e.g. "/actions/pickup"; empty for the domain
  SourceLocation where;    ///< file:line:column of the value (of the member name for a binding)
  std::string message;     ///< what is wrong
  std::string suggestion;  ///< the change that fixes it, e.g. "rename \"pickup\" to \"pickUp\""
  /// The geometric checks: the motion failure behind the finding (its stage, robot, the
  /// distance beyond the workspace or the link and body of a collision), if one is.
  std::optional<MotionFailure> failure;
};

/// What World's constructor throws for a location no robot can reach with any of its
/// grasps: an InvalidArgument whose what() is ToString(finding()), with the finding as
/// data (check "unreachable_location", the pointer "/locations/i/pose", its file:line:column,
/// the failure of the grasp that came nearest, with its distance beyond the workspace).
class UnreachableLocation : public InvalidArgument {
 public:
  UnreachableLocation(SceneFinding finding, std::vector<MotionFailure> failures);
  const SceneFinding& finding() const { return finding_; }
  /// Every robot's and grasp's failure there, in scene order.
  const std::vector<MotionFailure>& failures() const { return failures_; }

 private:
  SceneFinding finding_;
  std::vector<MotionFailure> failures_;
};

/// "file:line:col: error: /pointer: message (suggestion)".
std::string ToString(const SceneFinding& finding);

/// Overlaps up to this depth (m) are contact, not interpenetration (objects resting on
/// the table touch it).
inline constexpr double kContactTolerance = 1e-3;

/// The 1-based line and column of the value at `pointer` in `json_text` (RFC 6901 pointer,
/// "" is the root), or of the member's name when `member_name` is true; nullopt when the
/// text is not JSON or has no such value.
std::optional<std::pair<std::size_t, std::size_t>> LocateJsonPointer(std::string_view json_text,
                                                                     std::string_view pointer,
                                                                     bool member_name = false);

/// Up to three names of `candidates` that `name` may have meant: an equal name up to case
/// first, then the closest ones by edit distance (at most max(2, |name| / 3) edits).
std::vector<std::string> DidYouMean(std::string_view name, const std::vector<std::string>& candidates);

/// unknown_binding, missing_binding, binding_argument: the scene's "actions" against the
/// domain's actions. `scene_text` is the scene's JSON (for positions; may be empty, then
/// positions are 0). Domains whose actions get their motions from the stateful externs
/// (state_map.h) need no bindings: missing_binding is not reported for them.
std::vector<SceneFinding> CheckActionBindings(const Scene& scene, std::string_view scene_text,
                                              const planner::Domain& domain);

/// unknown_extern, extern_arity: the domain's declared externs against the generic ones.
/// Positions are in `domain_text` (file `domain_file`).
std::vector<SceneFinding> CheckExterns(const planner::Domain& domain, std::string_view domain_text,
                                       const std::filesystem::path& domain_file);

/// unreachable_object, interpenetration, home_collision, region_too_small (checked on the
/// World's bounded and exact models; `scene_text` gives positions).
std::vector<SceneFinding> CheckSceneGeometry(const World& world, std::string_view scene_text);

/// Every check of a scenario folder (domain.kab, problem.kab, scene.json); throws what
/// LoadScene, planner::ParseTask and World throw for files that do not load at all.
std::vector<SceneFinding> CheckScenario(const std::filesystem::path& dir);

}  // namespace kaboum::tamp
