#pragma once
/// @file
/// The DDS side of several kaboumd on one domain (kaboumd --cluster; docs/deploy.md, Several
/// daemons): feeds a ClaimBook with what the bus says and turns its Actions into claims on
/// the claim topic and into requests for the daemon to plan or give up.
///
///  - Requests: every daemon reads every PlanRequest and keeps it until some daemon published
///    its verdict, so whichever daemon wins it (first, or after a takeover) has its content:
///    no shared storage is needed.
///  - Claims and heartbeats travel on kaboum/claim (one instance per daemon, every sample
///    kept). A daemon writes a heartbeat every kHeartbeatS; a peer not heard from for
///    kPeerLostS is lost (ClaimBook::PeerLost: the requests it had started and not finished
///    are taken over by a survivor).
///  - Verdicts: every daemon reads every PlanStatus; a terminal one (from any daemon, this one
///    included) finishes the request in the book and drops its content. A status in state
///    kExecuting marks the request as executing, so a survivor that takes it over fails it
///    "interrupted" instead of planning it again (the executor stopped the robot when the
///    owner's branch liveliness was lost).
///  - Start-up: the book is not ticked for kStartupGraceS, so a daemon first learns its peers
///    and the verdicts already published (PlanStatus is transient local) before it claims;
///    its journal's pending requests are offered to the book like requests from the bus.
///
/// Thread safety: none; used by the daemon's DDS loop only.

#include <cstdint>
#include <deque>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "kaboum/protocol/dds.h"
#include "kaboum/server/claim.h"

namespace kaboum::server {

/// A daemon's period between heartbeats on the claim topic, seconds.
inline constexpr double kHeartbeatS = 0.25;
/// A peer not heard from for this long is lost, seconds: eight heartbeats, so a daemon that
/// is only slow (a loaded host) is not taken for dead.
inline constexpr double kPeerLostS = 2.0;
/// A starting daemon claims nothing for this long, seconds (see the file comment).
inline constexpr double kStartupGraceS = 1.0;

class Cluster {
 public:
  /// Creates the claim writer and the claim and status readers on `participant` (which must
  /// outlive the cluster). `self_id` is the daemon's ProcessSource. Throws IoError on a DDS
  /// failure (e.g. a secure profile that does not grant the claim topic).
  Cluster(protocol::Participant& participant, std::string self_id, ClaimOptions options = {});

  /// A request read from the bus (or, `from_journal`, this daemon's journal at start) at
  /// time `now` (seconds, any steady origin, non-decreasing).
  void Offer(const protocol::PlanRequest& request, double now, bool from_journal = false);
  /// Whether the request is open here (seen, no verdict yet).
  bool Knows(const ClaimKey& key) const { return requests_.count(key) != 0; }

  /// A request to plan now (this daemon won it).
  struct Start {
    protocol::PlanRequest request;
    /// Re-read from this daemon's journal (Accept it as resumed).
    bool from_journal = false;
    /// The daemon that had started it and was lost (empty: not a takeover).
    std::string taken_over_from;
    /// ... and it was executing the request.
    bool was_executing = false;
  };
  struct Work {
    std::vector<Start> start;
    /// Requests this daemon started and lost to a better claim: stop them silently.
    std::vector<ClaimKey> yield;
  };
  /// One round at `now`: reads claims, heartbeats and statuses, declares silent peers lost,
  /// ticks the book (`accepting`: this daemon's queue has room), writes the claims and the
  /// heartbeat due, and returns what to plan and what to give up.
  Work Poll(double now, bool accepting);

  /// {"daemons_alive", "claims_won", "taken_over", "yielded", "peers_lost", "open"}.
  nlohmann::json Stats() const;

 private:
  void Finish(const ClaimKey& key);
  void Publish(const Claim& claim);

  std::string self_;
  ClaimBook book_;
  protocol::Writer<protocol::Claim> claim_writer_;
  protocol::Reader<protocol::Claim> claim_reader_;
  protocol::Reader<protocol::PlanStatus> status_reader_;
  double started_at_ = -1.0;  // the first Offer's or Poll's time
  double next_heartbeat_ = 0.0;
  std::map<std::string, double> heard_;  // peers alive: when last heard from
  struct Open {
    protocol::PlanRequest request;
    bool from_journal = false;
    bool executing = false;  // a daemon reported it executing
    std::string lost_owner;  // the owner lost while it had it
  };
  std::map<ClaimKey, Open> requests_;
  std::deque<ClaimKey> finished_;  // finished keys the book remembers, oldest first
  std::uint64_t claims_won_ = 0, taken_over_ = 0, yielded_ = 0, peers_lost_ = 0;
};

}  // namespace kaboum::server
