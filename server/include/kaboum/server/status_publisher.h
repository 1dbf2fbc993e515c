#pragma once
/// @file
/// The daemon's DDS writers: request statuses, results and branches (the RequestSink of its
/// RequestTable) and command replies. Every sample is stamped with the daemon's process
/// source. Replies take key slots of their own: the last `retention` stay durable, older
/// ones are vacated and their slots reused, so the reply instances stay bounded.
///
/// Thread safety: every method may be called concurrently (DDS writers are thread safe;
/// the reply slots have their own mutex).

#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>

#include "kaboum/protocol/dds.h"
#include "kaboum/server/request_table.h"

namespace kaboum::server {

class StatusPublisher final : public RequestSink {
 public:
  /// Creates the writers on `participant`, which must outlive the publisher.
  StatusPublisher(protocol::Participant& participant, std::string source);

  void PublishStatus(const protocol::PlanStatus& status) override;
  void Vacate(std::uint32_t slot, std::size_t branches) override;
  /// (their source set here; slots are the caller's).
  void PublishResult(protocol::PlanResult result) override;
  void PublishBranch(protocol::PlanBranch branch) override;
  /// Publishes a reply on a new slot and vacates the oldest beyond `retention`.
  void PublishReply(protocol::Reply reply, std::size_t retention);
  const std::string& source() const { return source_; }

 private:
  const std::string source_;
  protocol::Writer<protocol::PlanStatus> status_writer_;
  protocol::Writer<protocol::PlanResult> result_writer_;
  protocol::Writer<protocol::PlanBranch> branch_writer_;
  protocol::Writer<protocol::Reply> reply_writer_;
  std::mutex reply_mu_;
  SlotPool reply_slots_;
  std::deque<std::uint32_t> replies_;  // reply slots, oldest first
};

}  // namespace kaboum::server
