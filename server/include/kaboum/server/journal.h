#pragma once
/// @file
/// The request journal: an append-only JSON-lines file in the state folder recording every
/// accepted request, every request handed to the executor, and every finished one, so a
/// restarted kaboumd re-queues the requests it accepted but never finished, and reports the
/// ones that were executing as failed ("interrupted": the executor stopped the robot when
/// the daemon's liveliness was lost, so re-running the plan from its start is not safe).
/// Each line is flushed before Append returns.
///
/// The last JournalOptions::finished_retention finished requests are kept as well, each as one
/// record of what a client or the live page shows of a finished request (FinishedRequest:
/// verdict, phase, reason, message, stats, the plan tree and the scene document), so a restarted
/// daemon republishes them (RequestTable restores them) instead of forgetting them.
///
/// The file is compacted to the pending requests and the kept finished ones when it is
/// opened and again while running, whenever it exceeds both JournalOptions::compact_bytes
/// and twice the bytes of those records ("live" records): so on a daemon that runs for
/// months it stays below max(compact_bytes, 2 x live) plus one record. A compaction writes
/// the live records to `<path>.tmp`, fsyncs it, renames it over the journal and fsyncs the
/// folder, so a crash at any point leaves either the old or the new file, both holding every
/// pending request.
///
/// Thread safety: Accepted, Executing, Finished and the accessors may be called concurrently.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "kaboum/protocol/messages.h"

namespace kaboum::server {

/// How a Journal bounds its file.
struct JournalOptions {
  /// The file is compacted while running once it is larger than this many bytes and than
  /// twice the pending records, >= 1024 (smaller values are raised to 1024). Default 1 MiB.
  std::uint64_t compact_bytes = std::uint64_t{1} << 20;
  /// Called during every compaction while running, with the journal locked: once after the
  /// new file is written and synced but before it replaces the journal (false), once after
  /// the rename (true). For crash tests; empty by default.
  std::function<void(bool replaced)> on_compaction;
  /// Finished requests kept (the most recent ones), each with its FinishedRequest record;
  /// 0 (default): a finished request leaves the journal. kaboumd sets it to
  /// ServerLimits::finished_retention, the requests its table retains.
  std::size_t finished_retention = 0;
};

/// What a journal keeps of a finished request.
struct FinishedRequest {
  std::string client_id;
  std::string request_id;
  protocol::RequestState state = protocol::RequestState::kSucceeded;
  std::string phase;
  std::string reason;
  std::string message;
  /// The plan tree (protocol/plan_tree.h) as JSON text; empty when no plan was found.
  std::string plan_json;
  /// The request's scene document (PlanRequest::scene_inline), for the live page's 3D.
  std::string scene_inline;
  /// The final status's stats (JSON text: timings, counters, a failed plan's "failures").
  std::string stats_json;
};

class Journal {
 public:
  /// Opens (creating) `path`; an empty path makes a journal that records nothing. Reads the
  /// existing records first and compacts the file to the pending requests. A truncated last
  /// line (a crash mid-write) is ignored; any other line that is not JSON or not a record
  /// is skipped and described in problems(). Throws IoError if the file cannot be written.
  explicit Journal(std::filesystem::path path = {}, JournalOptions options = {});

  /// Records an accepted request.
  void Accepted(const protocol::PlanRequest& request);
  /// Records that a request's plan was handed to the executor.
  void Executing(const std::string& client_id, const std::string& request_id);
  /// Records that a request reached a terminal state, without keeping it (a request another
  /// daemon holds).
  void Finished(const std::string& client_id, const std::string& request_id,
                protocol::RequestState state);
  /// Records that a request reached a terminal state and keeps `finished` (up to
  /// finished_retention of them, the oldest dropped).
  void Finished(const FinishedRequest& finished);
  /// Requests accepted but not finished when the journal was opened (oldest first).
  const std::vector<protocol::PlanRequest>& pending() const { return pending_; }
  /// The kept finished requests when the journal was opened (oldest first, at most
  /// finished_retention).
  const std::vector<FinishedRequest>& finished() const { return finished_; }
  /// Lines skipped when the journal was opened, each as "<path>:<line>: <what was expected>"
  /// (for the daemon's log).
  const std::vector<std::string>& problems() const { return problems_; }
  /// The pending requests that were executing when the journal was opened.
  bool was_executing(const std::string& client_id, const std::string& request_id) const {
    return executing_.count({client_id, request_id}) > 0;
  }
  /// Bytes in the journal file now.
  std::uint64_t file_bytes() const;
  /// Compactions done while running (not counting the one at open).
  std::size_t compactions() const;
  /// Why the last compaction while running failed (empty: none failed). A failed one leaves
  /// the journal as it was (complete) and is retried after compact_bytes more.
  std::string compaction_error() const;

 private:
  using Id = std::pair<std::string, std::string>;
  std::filesystem::path path_;
  JournalOptions options_;
  mutable std::mutex mutex_;
  std::ofstream out_;
  std::vector<protocol::PlanRequest> pending_;
  std::vector<FinishedRequest> finished_;
  std::set<Id> executing_;
  std::vector<std::string> problems_;
  // Bytes of the records of every request accepted and not finished (what a compaction
  // keeps), the file size, and the compactions while running; guarded by mutex_.
  std::map<Id, std::uint64_t> live_;
  // The kept finished requests' record bytes, oldest first (also counted in live_bytes_).
  std::deque<std::pair<Id, std::uint64_t>> kept_;
  std::uint64_t live_bytes_ = 0;
  std::uint64_t file_bytes_ = 0;
  std::size_t compactions_ = 0;
  std::uint64_t retry_bytes_ = 0;  // after a failed compaction: not before this size
  std::string compaction_error_;

  enum class Op { kAccepted, kExecuting, kFinished };
  // Appends `line`, the `op` record of request `id` (kFinished: `keep` it), keeps live_ and
  // kept_ up to date and compacts the file when it is due.
  void Append(const Id& id, const std::string& line, Op op, bool keep = false);
  void CompactLocked();
};

}  // namespace kaboum::server
