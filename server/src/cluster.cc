#include "kaboum/server/cluster.h"

#include <spdlog/spdlog.h>

#include <utility>

namespace kaboum::server {
namespace {

// Finished requests the book remembers (so a late copy of a request is not planned again).
constexpr std::size_t kFinishedMemory = 65536;

}  // namespace

Cluster::Cluster(protocol::Participant& participant, std::string self_id, ClaimOptions options)
    : self_(std::move(self_id)),
      book_(self_, options),
      claim_writer_(participant),
      claim_reader_(participant),
      status_reader_(participant) {}

void Cluster::Offer(const protocol::PlanRequest& request, double now, bool from_journal) {
  if (started_at_ < 0.0) started_at_ = now;
  const ClaimKey key{request.client_id, request.request_id};
  if (book_.IsFinished(key)) return;
  auto [it, fresh] = requests_.try_emplace(key);
  if (!fresh) return;
  it->second.request = request;
  it->second.from_journal = from_journal;
  book_.Offer(key, now);
}

void Cluster::Finish(const ClaimKey& key) {
  requests_.erase(key);
  book_.Finished(key);
  finished_.push_back(key);
  if (finished_.size() > kFinishedMemory) {
    book_.Forget(finished_.front());
    finished_.pop_front();
  }
}

void Cluster::Publish(const Claim& claim) {
  protocol::Claim c;
  c.client_id = claim.request.client_id;
  c.request_id = claim.request.request_id;
  c.epoch = claim.epoch;
  c.started = claim.started;
  c.source = self_;
  claim_writer_.Write(c);
}

Cluster::Work Cluster::Poll(double now, bool accepting) {
  if (started_at_ < 0.0) started_at_ = now;
  // Verdicts first: a request finished by its owner is never taken over.
  for (std::vector<protocol::PlanStatus> batch; !(batch = status_reader_.Take(256)).empty();) {
    for (const auto& s : batch) {
      if (s.request_id.empty()) continue;  // a vacated slot
      const ClaimKey key{s.client_id, s.request_id};
      if (protocol::IsTerminal(s.state)) {
        if (!book_.IsFinished(key)) Finish(key);
      } else if (s.state == protocol::RequestState::kExecuting) {
        if (auto it = requests_.find(key); it != requests_.end()) it->second.executing = true;
      }
    }
  }
  for (std::vector<protocol::Claim> batch; !(batch = claim_reader_.Take(256)).empty();) {
    for (const auto& c : batch) {
      if (c.source == self_) continue;
      if (!heard_.count(c.source)) {
        spdlog::info("kaboumd: daemon {} joined", c.source);
        book_.PeerAlive(c.source);
      }
      heard_[c.source] = now;
      if (c.request_id.empty()) continue;  // a heartbeat
      book_.Receive({{c.client_id, c.request_id}, c.source, c.epoch, c.started});
    }
  }
  for (auto it = heard_.begin(); it != heard_.end();) {
    if (now - it->second < kPeerLostS) {
      ++it;
      continue;
    }
    const std::string lost = it->first;
    it = heard_.erase(it);
    ++peers_lost_;
    std::size_t owned = 0;
    for (auto& [key, open] : requests_) {
      if (book_.Owner(key) == lost) {
        open.lost_owner = lost;
        ++owned;
      }
    }
    spdlog::warn("kaboumd: daemon {} lost (silent for {} s); {} open requests it held", lost,
                 kPeerLostS, owned);
    book_.PeerLost(lost, now);
  }
  if (now >= next_heartbeat_) {
    protocol::Claim heartbeat;
    heartbeat.source = self_;
    claim_writer_.Write(heartbeat);
    next_heartbeat_ = now + kHeartbeatS;
  }
  Work work;
  if (now < started_at_ + kStartupGraceS) return work;
  book_.SetAccepting(accepting);
  ClaimBook::Actions actions = book_.Tick(now);
  for (const auto& claim : actions.publish) Publish(claim);
  for (const auto& s : actions.start) {
    const auto it = requests_.find(s.request);
    if (it == requests_.end()) continue;  // the book starts offered requests only
    Start start;
    start.request = it->second.request;
    start.from_journal = it->second.from_journal;
    // A takeover: the owner had started it (the book's next epoch), or had claimed it when
    // it was lost (its start may not have reached this daemon).
    if (s.taken_over || !it->second.lost_owner.empty()) {
      start.taken_over_from =
          it->second.lost_owner.empty() ? "a lost daemon" : it->second.lost_owner;
      start.was_executing = it->second.executing;
      ++taken_over_;
    }
    ++claims_won_;
    work.start.push_back(std::move(start));
  }
  yielded_ += actions.yield.size();
  work.yield = std::move(actions.yield);
  return work;
}

nlohmann::json Cluster::Stats() const {
  return {{"daemons_alive", heard_.size() + 1}, {"claims_won", claims_won_},
          {"taken_over", taken_over_},          {"yielded", yielded_},
          {"peers_lost", peers_lost_},          {"open", requests_.size()}};
}

}  // namespace kaboum::server
