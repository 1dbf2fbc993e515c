#pragma once
/// @file
/// External procedures (paper §5.3): C++ code binds a name to a procedure that receives
/// ground argument symbols (object names) and returns a truth value or a term (an object
/// or symbol name, or a number). `extern*(...)` calls are memoised by argument tuple in an
/// `ExternCache`, which callers may share across plans (a daemon shares one per scene) and
/// persist (`ToJson` / `LoadJson`). Plain `extern(...)` calls are made every time.
///
/// Thread safety: registration is not thread-safe (register before planning); `Call`,
/// statistics and the cache are safe to use from several planning threads at once.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kaboum::planner {

/// The result of an extern procedure.
struct ExternValue {
  enum class Kind { kTruth, kSymbol, kNumber };
  Kind kind = Kind::kTruth;
  bool truth = false;
  std::string symbol;
  double number = 0.0;

  static ExternValue Truth(bool value) { return {Kind::kTruth, value, {}, 0.0}; }
  static ExternValue Symbol(std::string name) { return {Kind::kSymbol, false, std::move(name), 0.0}; }
  static ExternValue Number(double value) { return {Kind::kNumber, false, {}, value}; }
  /// The value as a term name: the symbol, or the number printed with %.17g.
  std::string AsTermName() const;
  bool operator==(const ExternValue&) const = default;
};

/// An external procedure. `args` are the names of the ground argument objects/values.
/// It may throw; the exception propagates out of Plan().
using ExternProcedure = std::function<ExternValue(std::span<const std::string> args)>;

/// Per-procedure counters. `calls` counts executions of the procedure itself (cache
/// misses and uncached calls); `cache_hits` counts extern* calls answered from the cache.
struct ExternStats {
  std::uint64_t calls = 0;
  std::uint64_t cache_hits = 0;
  double seconds = 0.0;
};

/// A memo table for extern* results, keyed by procedure name and argument tuple.
/// Thread-safe.
class ExternCache {
 public:
  /// The cached value for name(args), if any.
  bool Lookup(std::string_view name, std::span<const std::string> args, ExternValue* out) const;
  void Store(std::string_view name, std::span<const std::string> args, ExternValue value);
  std::size_t size() const;
  void Clear();
  /// Serialises every entry as a JSON array of {"proc","args","kind","value"}.
  std::string ToJson() const;
  /// Adds the entries of a ToJson() document. Throws ParseError on malformed input.
  void LoadJson(std::string_view json);

 private:
  static std::string Key(std::string_view name, std::span<const std::string> args);
  mutable std::mutex mutex_;
  std::map<std::string, ExternValue> entries_;
};

/// Binds extern names to procedures; owns (or shares) the extern* cache and statistics.
class ExternRegistry {
 public:
  /// A registry with its own, fresh cache.
  ExternRegistry();
  /// A registry that memoises into `cache` (shared with other registries / plans).
  /// Precondition: cache != nullptr (throws InvalidArgument).
  explicit ExternRegistry(std::shared_ptr<ExternCache> cache);
  ExternRegistry(const ExternRegistry&) = delete;
  ExternRegistry& operator=(const ExternRegistry&) = delete;

  /// Binds `name` (replacing an earlier binding). Throws InvalidArgument on an empty name
  /// or an empty procedure.
  void Register(std::string name, ExternProcedure procedure);
  /// Convenience: a procedure returning a truth value.
  void RegisterPredicate(std::string name,
                         std::function<bool(std::span<const std::string>)> procedure);
  /// Convenience: a procedure returning a symbol (object name).
  void RegisterFunction(std::string name,
                        std::function<std::string(std::span<const std::string>)> procedure);

  /// Called with the arguments and the value of every extern* call of `name` that the
  /// cache answers (the procedure does not run): for a layer that keeps per-request records
  /// of what its procedures found (the TAMP externs' failure record) when the answer was
  /// computed by an earlier plan sharing the cache. Register before planning; replaces an
  /// earlier hook of `name`.
  void SetCacheHitHook(std::string name,
                       std::function<void(std::span<const std::string>, const ExternValue&)> hook);

  bool Contains(std::string_view name) const;
  std::vector<std::string> names() const;

  /// Calls `name(args)`; with `cached`, answers from / stores into the cache. If
  /// `cache_hit` is given it is set to whether the cache answered. Throws InvalidArgument
  /// if `name` is not registered; rethrows what the procedure throws.
  ExternValue Call(std::string_view name, std::span<const std::string> args, bool cached,
                   bool* cache_hit = nullptr) const;

  /// Statistics of one procedure (zeros if never called).
  ExternStats stats(std::string_view name) const;
  /// Statistics of every procedure called so far.
  std::map<std::string, ExternStats> all_stats() const;
  void ResetStats();

  ExternCache& cache() const { return *cache_; }
  std::shared_ptr<ExternCache> shared_cache() const { return cache_; }

 private:
  std::map<std::string, ExternProcedure, std::less<>> procedures_;
  std::map<std::string,
           std::function<void(std::span<const std::string>, const ExternValue&)>,
           std::less<>>
      cache_hit_hooks_;
  std::shared_ptr<ExternCache> cache_;
  mutable std::mutex stats_mutex_;
  mutable std::map<std::string, ExternStats, std::less<>> stats_;
};

}  // namespace kaboum::planner
