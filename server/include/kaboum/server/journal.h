#pragma once
/// @file
/// The request journal: an append-only JSON-lines file in the state folder recording every
/// accepted request and every finished one, so a restarted kaboumd re-queues the requests
/// it accepted but never finished. Each line is flushed before Append returns.
///
/// Thread safety: Append and Pending may be called concurrently.

#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <vector>

#include "kaboum/protocol/messages.h"

namespace kaboum::server {

class Journal {
 public:
  /// Opens (creating) `path`; an empty path makes a journal that records nothing. Reads the
  /// existing records first (a truncated last line from a crash is ignored) and compacts the
  /// file to the pending requests. Throws IoError if the file cannot be written.
  explicit Journal(std::filesystem::path path = {});

  /// Records an accepted request.
  void Accepted(const protocol::PlanRequest& request);
  /// Records that a request reached a terminal state.
  void Finished(const std::string& client_id, const std::string& request_id,
                protocol::RequestState state);
  /// Requests accepted but not finished when the journal was opened (oldest first).
  const std::vector<protocol::PlanRequest>& pending() const { return pending_; }

 private:
  std::filesystem::path path_;
  std::mutex mutex_;
  std::ofstream out_;
  std::vector<protocol::PlanRequest> pending_;

  void Append(const std::string& line);
};

}  // namespace kaboum::server
