#include "kaboum/server/status_publisher.h"

#include <utility>

namespace kaboum::server {

StatusPublisher::StatusPublisher(protocol::Participant& participant, std::string source)
    : source_(std::move(source)),
      status_writer_(participant),
      result_writer_(participant),
      branch_writer_(participant),
      reply_writer_(participant) {}

void StatusPublisher::PublishStatus(const protocol::PlanStatus& status) {
  status_writer_.Write(status);
}

void StatusPublisher::Vacate(std::uint32_t slot, std::size_t branches) {
  protocol::PlanBranch b;
  b.source = source_;
  b.slot = slot;
  for (std::uint32_t id = 0; id < branches; ++id) {
    b.branch_id = id;
    branch_writer_.Write(b);
  }
  protocol::PlanResult r;
  r.source = source_;
  r.slot = slot;
  result_writer_.Write(r);
  protocol::PlanStatus s;
  s.source = source_;
  s.slot = slot;
  s.stamp_ns = protocol::SteadyNowNs();
  status_writer_.Write(s);
}

void StatusPublisher::PublishResult(protocol::PlanResult result) {
  result.source = source_;
  result_writer_.Write(result);
}

void StatusPublisher::PublishBranch(protocol::PlanBranch branch) {
  branch.source = source_;
  branch_writer_.Write(branch);
}

void StatusPublisher::PublishReply(protocol::Reply reply, std::size_t retention) {
  std::lock_guard lock(reply_mu_);
  reply.source = source_;
  reply.slot = reply_slots_.Take();
  reply_writer_.Write(reply);
  replies_.push_back(reply.slot);
  while (replies_.size() > retention) {
    protocol::Reply vacant;
    vacant.source = source_;
    vacant.slot = replies_.front();
    reply_writer_.Write(vacant);
    reply_slots_.Release(replies_.front());
    replies_.pop_front();
  }
}

}  // namespace kaboum::server
