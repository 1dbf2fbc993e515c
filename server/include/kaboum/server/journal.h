#pragma once
/// @file
/// The request journal: an append-only JSON-lines file in the state folder recording every
/// accepted request, every request handed to the executor, and every finished one, so a
/// restarted kaboumd re-queues the requests it accepted but never finished, and reports the
/// ones that were executing as failed ("interrupted": the executor stopped the robot when
/// the daemon's liveliness was lost, so re-running the plan from its start is not safe).
/// Each line is flushed before Append returns.
///
/// The file is compacted to the pending requests when it is opened and again while running,
/// whenever it exceeds both JournalOptions::compact_bytes and twice the bytes of the pending
/// requests' records: so on a daemon that runs for months it stays below
/// max(compact_bytes, 2 x pending) plus one record. A compaction writes the pending records
/// to `<path>.tmp`, fsyncs it, renames it over the journal and fsyncs the folder, so a crash
/// at any point leaves either the old or the new file, both holding every pending request.
///
/// Thread safety: Accepted, Executing, Finished and the accessors may be called concurrently.

#include <cstdint>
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
  /// Records that a request reached a terminal state.
  void Finished(const std::string& client_id, const std::string& request_id,
                protocol::RequestState state);
  /// Requests accepted but not finished when the journal was opened (oldest first).
  const std::vector<protocol::PlanRequest>& pending() const { return pending_; }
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
  std::set<Id> executing_;
  std::vector<std::string> problems_;
  // Bytes of the records of every request accepted and not finished (what a compaction
  // keeps), the file size, and the compactions while running; guarded by mutex_.
  std::map<Id, std::uint64_t> live_;
  std::uint64_t live_bytes_ = 0;
  std::uint64_t file_bytes_ = 0;
  std::size_t compactions_ = 0;
  std::uint64_t retry_bytes_ = 0;  // after a failed compaction: not before this size
  std::string compaction_error_;

  enum class Op { kAccepted, kExecuting, kFinished };
  // Appends `line`, the `op` record of request `id`, keeps live_ up to date and compacts
  // the file when it is due.
  void Append(const Id& id, const std::string& line, Op op);
  void CompactLocked();
};

}  // namespace kaboum::server
