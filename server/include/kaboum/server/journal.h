#pragma once
/// @file
/// The request journal: an append-only JSON-lines file in the state folder recording every
/// accepted request, every request handed to the executor, and every finished one, so a
/// restarted kaboumd re-queues the requests it accepted but never finished, and reports the
/// ones that were executing as failed ("interrupted": the executor stopped the robot when
/// the daemon's liveliness was lost, so re-running the plan from its start is not safe).
/// Each line is flushed before Append returns.
///
/// Thread safety: Append and Pending may be called concurrently.

#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "kaboum/protocol/messages.h"

namespace kaboum::server {

class Journal {
 public:
  /// Opens (creating) `path`; an empty path makes a journal that records nothing. Reads the
  /// existing records first and compacts the file to the pending requests. A truncated last
  /// line (a crash mid-write) is ignored; any other line that is not JSON or not a record
  /// is skipped and described in problems(). Throws IoError if the file cannot be written.
  explicit Journal(std::filesystem::path path = {});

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

 private:
  std::filesystem::path path_;
  std::mutex mutex_;
  std::ofstream out_;
  std::vector<protocol::PlanRequest> pending_;
  std::set<std::pair<std::string, std::string>> executing_;
  std::vector<std::string> problems_;

  void Append(const std::string& line);
};

}  // namespace kaboum::server
