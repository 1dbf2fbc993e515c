// `kaboum geometry simplify|decompose|check ...`: bounding meshes and bounding convex
// decompositions from mesh files, with a stats table (or --json) and an independent check.
// Exit codes (kaboum::ExitCode): kSuccess, kFailed when the check finds a violation or the
// result could not be certified within ε, kBadInput for a bad file, format or ε.

#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "exit_guard.h"
#include "kaboum/client/cli.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/convex_decomposition.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/preprocess_cache.h"

namespace kaboum::client {
namespace {

using namespace kaboum::geometry;

struct GeometryCommandOptions {
  std::string input, output, approx;
  double epsilon = 0.0;
  bool json = false;
  bool inward = false;
  bool no_cache = false;
  bool no_check = false;
  std::string cache_dir;
  std::size_t target_vertices = 0;
  std::size_t samples = 20000;
  std::size_t max_check_vertices = 0;
  double tolerance = 1e-9;
};

using Row = std::pair<std::string, std::string>;

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

void Print(const std::vector<Row>& rows, const nlohmann::json& json, bool as_json) {
  if (as_json) {
    std::cout << json.dump(2) << "\n";
    return;
  }
  std::size_t width = 0;
  for (const auto& r : rows) width = std::max(width, r.first.size());
  for (const auto& r : rows) {
    std::cout << r.first << std::string(width + 2 - r.first.size(), ' ') << r.second << "\n";
  }
}

void CheckEpsilon(double epsilon) {
  if (!(epsilon > 0.0) || !std::isfinite(epsilon)) {
    throw InvalidArgument("-e/--epsilon = " + Num(epsilon) + ", expected a finite value > 0 (m)");
  }
}

std::unique_ptr<PreprocessCache> OpenCache(const GeometryCommandOptions& o) {
  if (o.no_cache) return nullptr;
  return std::make_unique<PreprocessCache>(o.cache_dir.empty()
                                               ? PreprocessCache::DefaultDirectory()
                                               : std::filesystem::path(o.cache_dir));
}

MeasureOptions Measure(const GeometryCommandOptions& o) {
  MeasureOptions m;
  m.samples = o.samples;
  m.tolerance = o.tolerance;
  m.max_vertices = o.max_check_vertices;
  return m;
}

void AddReport(const ApproximationReport& r, std::vector<Row>& rows, nlohmann::json& j) {
  rows.emplace_back("vertices tested", std::to_string(r.vertices_tested));
  rows.emplace_back("vertices outside", std::to_string(r.vertices_outside));
  rows.emplace_back("  of which input inverted (w<=0)",
                    std::to_string(r.vertices_outside_inverted));
  rows.emplace_back("max outside distance [m]", Num(r.max_outside_distance));
  rows.emplace_back("one-sided Hausdorff [m]", Num(r.hausdorff));
  rows.emplace_back("surface samples", std::to_string(r.samples));
  j["vertices_tested"] = r.vertices_tested;
  j["vertices_outside"] = r.vertices_outside;
  j["vertices_outside_inverted"] = r.vertices_outside_inverted;
  j["max_outside_distance"] = r.max_outside_distance;
  j["hausdorff"] = r.hausdorff;
  j["samples"] = r.samples;
}

// Cache lookup shared by simplify and decompose: `load` returns std::optional<T> for the
// key, `compute` builds the value on a miss (then stored).
template <typename T, typename Load, typename Compute, typename Store>
T LoadOrCompute(PreprocessCache* cache, Load&& load, Compute&& compute, Store&& store, bool* hit) {
  *hit = false;
  if (cache != nullptr) {
    if (auto cached = load(*cache)) {
      *hit = true;
      return std::move(*cached);
    }
  }
  T value = compute();
  if (cache != nullptr) store(*cache, value);
  return value;
}

// The stats table and JSON both commands start with.
void AddInputRows(const char* command, const GeometryCommandOptions& o, const LoadedMesh& in,
                  std::vector<Row>& rows, nlohmann::json& j) {
  rows = {{"input", o.input},
          {"repair", in.repair.Summary()},
          {"input vertices", std::to_string(in.mesh.num_vertices())},
          {"input triangles", std::to_string(in.mesh.num_triangles())},
          {"output", o.output}};
  j = {{"command", command},
       {"input", o.input},
       {"output", o.output},
       {"epsilon", o.epsilon},
       {"input_vertices", in.mesh.num_vertices()},
       {"input_triangles", in.mesh.num_triangles()}};
}

void AddCacheRows(bool hit, const PreprocessCache* cache, const GeometryCommandOptions& o,
                  std::vector<Row>& rows, nlohmann::json& j) {
  rows.emplace_back("epsilon [m]", Num(o.epsilon));
  rows.emplace_back("cache", hit ? "hit" : (cache ? "miss (stored)" : "off"));
  j["cache_hit"] = hit;
}

// The certified bound rows: the bound, its ratio to ε and the witness; returns whether the
// result is certified within ε.
bool AddCertificate(const CachedCertificate& c, double epsilon, std::vector<Row>& rows,
                    nlohmann::json& j) {
  const bool certified = c.certified_hausdorff <= epsilon;
  rows.emplace_back("certified Hausdorff [m]", Num(c.certified_hausdorff));
  rows.emplace_back("certified / epsilon", Num(c.certified_hausdorff / epsilon) +
                                               (certified ? " (certified)" : " (NOT certified)"));
  rows.emplace_back("witness [m]", Num(c.witness.x()) + " " + Num(c.witness.y()) + " " +
                                       Num(c.witness.z()) + " (at " + Num(c.lower_bound) + ")");
  j["certified_hausdorff"] = c.certified_hausdorff;
  j["certified_ratio"] = c.certified_hausdorff / epsilon;
  j["hausdorff_lower_bound"] = c.lower_bound;
  j["witness"] = {c.witness.x(), c.witness.y(), c.witness.z()};
  j["certified"] = certified;
  return certified;
}

// The enclosure check of the result as written to the file (unless --no-check), the time
// row and the output; returns the exit code (1 when an input vertex is outside).
template <typename Approx>
int FinishReport(const GeometryCommandOptions& o, const LoadedMesh& in, const Approx& approx,
                 bool check, std::chrono::steady_clock::time_point start, std::vector<Row>& rows,
                 nlohmann::json& j) {
  // The time reported is the command's own work (load, compute, save), not the check.
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  int code = 0;
  if (check) {
    const ApproximationReport r = MeasureApproximation(in.mesh, approx, Measure(o));
    AddReport(r, rows, j);
    if (r.vertices_outside > 0) code = 1;
  }
  rows.emplace_back("time [s]", Num(seconds));
  j["seconds"] = seconds;
  Print(rows, j, o.json);
  return code;
}

int RunSimplify(const GeometryCommandOptions& o) {
  CheckEpsilon(o.epsilon);
  const auto start = std::chrono::steady_clock::now();
  const LoadedMesh in = LoadMesh(o.input);
  BoundingMeshOptions options;
  options.epsilon = o.epsilon;
  options.target_vertices = o.target_vertices;
  options.direction = o.inward ? BoundingDirection::kInward : BoundingDirection::kOutward;
  auto cache = OpenCache(o);
  const CacheKey key = MakeCacheKey(in.mesh, "simplify eps=" + Num(o.epsilon) +
                                                 " target=" + std::to_string(o.target_vertices) +
                                                 (o.inward ? " inward" : " outward certified"));
  options.certify = !o.inward;
  BoundingMeshStats stats;
  CachedCertificate certificate;
  bool hit = false;
  const TriangleMesh out = LoadOrCompute<TriangleMesh>(
      cache.get(), [&](PreprocessCache& c) { return c.LoadMesh(key, &certificate); },
      [&] {
        TriangleMesh m = ComputeBoundingMesh(in.mesh, options, &stats);
        certificate = {stats.certified_hausdorff, stats.hausdorff_lower_bound, stats.witness};
        return m;
      },
      [&](PreprocessCache& c, const TriangleMesh& m) { c.StoreMesh(key, m, certificate); }, &hit);
  // The file is what `kaboum geometry check` reads: its enclosure is checked on the mesh as
  // written (float32 values for every format but .obj).
  const TriangleMesh written =
      o.inward ? SaveMesh(out, o.output) : SaveMesh(out, o.output, in.mesh);
  std::vector<Row> rows;
  nlohmann::json j;
  AddInputRows("simplify", o, in, rows, j);
  rows.emplace_back("output vertices", std::to_string(out.num_vertices()));
  rows.emplace_back("output triangles", std::to_string(out.num_triangles()));
  j["output_vertices"] = out.num_vertices();
  j["output_triangles"] = out.num_triangles();
  AddCacheRows(hit, cache.get(), o, rows, j);
  if (!hit) {
    rows.emplace_back("contractions", std::to_string(stats.contractions));
    rows.emplace_back("contractions/s (cpu)",
                      Num(stats.cpu_seconds > 0 ? stats.contractions / stats.cpu_seconds : 0));
    rows.emplace_back("unsupported triangles (kept)", std::to_string(stats.unsupported_triangles));
    j["contractions"] = stats.contractions;
    j["frozen_vertices"] = stats.frozen_vertices;
    j["unsupported_triangles"] = stats.unsupported_triangles;
    j["resimplifications"] = stats.resimplifications;
  }
  const bool certified = o.inward || AddCertificate(certificate, o.epsilon, rows, j);
  const int code = FinishReport(o, in, written, !o.no_check && !o.inward, start, rows, j);
  return code != 0 ? code : (certified ? 0 : 1);
}

int RunDecompose(const GeometryCommandOptions& o) {
  CheckEpsilon(o.epsilon);
  const auto start = std::chrono::steady_clock::now();
  const LoadedMesh in = LoadMesh(o.input);
  DecompositionOptions options;
  options.epsilon = o.epsilon;
  auto cache = OpenCache(o);
  const CacheKey key = MakeCacheKey(
      in.mesh, "decompose eps=" + Num(o.epsilon) + " shares=" + Num(options.simplify_share) + "/" +
                   Num(options.concavity_share) + " depth=" + std::to_string(options.max_depth));
  DecompositionStats stats;
  CachedCertificate certificate;
  bool hit = false;
  const ConvexSet pieces = LoadOrCompute<ConvexSet>(
      cache.get(), [&](PreprocessCache& c) { return c.LoadConvexSet(key, &certificate); },
      [&] {
        ConvexSet p = ComputeBoundingConvexDecomposition(in.mesh, options, &stats);
        certificate = {stats.certified_hausdorff, stats.hausdorff_lower_bound, stats.witness};
        return p;
      },
      [&](PreprocessCache& c, const ConvexSet& p) { c.StoreConvexSet(key, p, certificate); }, &hit);
  const ConvexSet written = SaveConvexSet(pieces, o.output);
  std::size_t total = 0;
  for (const auto& p : pieces) total += p.num_vertices();
  std::vector<Row> rows;
  nlohmann::json j;
  AddInputRows("decompose", o, in, rows, j);
  rows.emplace_back("pieces", std::to_string(pieces.size()));
  rows.emplace_back("output vertices", std::to_string(total));
  j["pieces"] = pieces.size();
  j["output_vertices"] = total;
  AddCacheRows(hit, cache.get(), o, rows, j);
  if (!hit) {
    rows.emplace_back("bounding mesh vertices", std::to_string(stats.bounding_mesh_vertices));
    rows.emplace_back("pieces over budget", std::to_string(stats.pieces_over_budget));
    j["bounding_mesh_vertices"] = stats.bounding_mesh_vertices;
    j["pieces_over_budget"] = stats.pieces_over_budget;
    rows.emplace_back("repaired pieces", std::to_string(stats.repaired_pieces));
    j["repaired_pieces"] = stats.repaired_pieces;
    j["repair_rounds"] = stats.repair_rounds;
    if (stats.largest_opening > 0.0) {
      std::ostringstream opening;
      opening << stats.largest_opening << " m"
              << (stats.surface_only
                      ? " (wider than eps/2: the pieces enclose the surface, not a solid)"
                      : "");
      rows.emplace_back("largest opening", opening.str());
    }
    j["largest_opening"] = stats.largest_opening;
    j["surface_only"] = stats.surface_only;
  }
  const bool certified = AddCertificate(certificate, o.epsilon, rows, j);
  const int code = FinishReport(o, in, written, !o.no_check, start, rows, j);
  return code != 0 ? code : (certified ? 0 : 1);
}

int RunCheck(const GeometryCommandOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const LoadedMesh original = LoadMesh(o.input);
  // The approximation is read as one mesh (all solids): inside any closed piece the
  // winding number is ≥ 1, so a union of pieces is measured correctly.
  MeshLoadOptions raw;
  raw.repair.orient_consistently = false;
  const LoadedMesh approx = LoadMesh(o.approx, raw);
  const ApproximationReport r = MeasureApproximation(original.mesh, approx.mesh, Measure(o));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<Row> rows = {{"original", o.input},
                           {"approximation", o.approx},
                           {"original vertices", std::to_string(original.mesh.num_vertices())},
                           {"approximation vertices", std::to_string(approx.mesh.num_vertices())},
                           {"approximation solids", std::to_string(approx.solids)},
                           {"tolerance [m]", Num(o.tolerance * r.diagonal)}};
  nlohmann::json j = {{"command", "check"},
                      {"original", o.input},
                      {"approximation", o.approx},
                      {"original_vertices", original.mesh.num_vertices()},
                      {"approximation_vertices", approx.mesh.num_vertices()},
                      {"tolerance", o.tolerance * r.diagonal}};
  AddReport(r, rows, j);
  rows.emplace_back("time [s]", Num(seconds));
  j["seconds"] = seconds;
  j["enclosed"] = r.vertices_outside == 0;
  Print(rows, j, o.json);
  return ToInt(r.vertices_outside == 0 ? ExitCode::kSuccess : ExitCode::kFailed);
}

// Bad input → kBadInput with a message naming the file/value; a failed check → kFailed.
template <typename F>
int Guard(F&& f) {
  return internal::RunGuarded("kaboum geometry", f);
}

void AddCommon(CLI::App* cmd, GeometryCommandOptions* o) {
  cmd->add_flag("--json", o->json, "Print the statistics as JSON");
  cmd->add_option("--samples", o->samples, "Surface samples for the Hausdorff distance")
      ->capture_default_str();
  cmd->add_option("--tolerance", o->tolerance,
                  "Enclosure tolerance as a fraction of the bounding-box diagonal")
      ->capture_default_str();
  cmd->add_option("--max-check-vertices", o->max_check_vertices,
                  "Check at most this many input vertices (0 = all)")
      ->capture_default_str();
}

}  // namespace

void AddGeometryCommands(CLI::App& app, int* exit_code) {
  auto* geometry = app.add_subcommand("geometry", "Bounding meshes and convex decompositions");
  geometry->require_subcommand(1);
  auto o = std::make_shared<GeometryCommandOptions>();

  auto* simplify = geometry->add_subcommand("simplify", "Bounding mesh simplification");
  simplify->add_option("input", o->input, "Input mesh (STL, OBJ, PLY, DAE, glTF, ...)")->required();
  simplify->add_option("-e,--epsilon", o->epsilon, "Error bound in metres (> 0)")->required();
  simplify->add_option("-o,--output", o->output, "Output mesh (.stl .ply .obj .gltf .glb)")
      ->required();
  simplify->add_flag("--inward", o->inward, "Inward variant (result enclosed by the input)");
  simplify->add_option("--target-vertices", o->target_vertices, "Also stop at this many vertices");
  simplify->add_flag("--no-cache", o->no_cache, "Do not read or write the preprocessing cache");
  simplify->add_option("--cache-dir", o->cache_dir,
                       "Cache folder (default $KABOUM_CACHE_DIR or ~/.cache/kaboum)");
  simplify->add_flag("--no-check", o->no_check, "Skip the enclosure/Hausdorff measurement");
  AddCommon(simplify, o.get());
  simplify->callback([o, exit_code] { *exit_code = Guard([&] { return RunSimplify(*o); }); });

  auto* decompose = geometry->add_subcommand("decompose", "Bounding convex decomposition");
  decompose->add_option("input", o->input, "Input mesh")->required();
  decompose->add_option("-e,--epsilon", o->epsilon, "Error bound in metres (> 0)")->required();
  decompose->add_option("-o,--output", o->output, "Output scene, one node per piece (.glb)")
      ->required();
  decompose->add_flag("--no-cache", o->no_cache, "Do not read or write the preprocessing cache");
  decompose->add_option("--cache-dir", o->cache_dir, "Cache folder");
  decompose->add_flag("--no-check", o->no_check, "Skip the enclosure/Hausdorff measurement");
  AddCommon(decompose, o.get());
  decompose->callback([o, exit_code] { *exit_code = Guard([&] { return RunDecompose(*o); }); });

  auto* check = geometry->add_subcommand(
      "check", "Measure enclosure (winding number) and one-sided Hausdorff of an approximation");
  check->add_option("original", o->input, "Original mesh")->required();
  check->add_option("approx", o->approx, "Approximation (mesh or multi-piece scene)")->required();
  AddCommon(check, o.get());
  check->callback([o, exit_code] { *exit_code = Guard([&] { return RunCheck(*o); }); });
}

}  // namespace kaboum::client
