#pragma once
/// @file
/// Which daemon plans a request when several kaboumd share one DDS domain (docs/deploy.md,
/// Several daemons). Every daemon sees every PlanRequest; each keeps a ClaimBook, feeds it
/// what it sees on the bus (requests, the claims of every daemon, which daemons are alive)
/// and does what Tick() says: publish a claim, start planning, give a request up. A pure
/// state machine over a caller-supplied clock, so it is unit-tested without DDS.
///
/// The rule. A daemon's weight for a request is a hash of the request's key and the daemon's
/// id (rendezvous hashing, ClaimWeight): every daemon computes the same ranking of the live
/// daemons for each request, and requests spread evenly. The daemon ranked k-th (0 = first)
/// among the live ones claims a request it has seen once k x backoff_s passed without a claim
/// from another (so a first-ranked daemon that is dead but not yet known dead, or one whose
/// queue is full, is passed over); a daemon that is not accepting waits until every accepting
/// one had its turn. A claim is published on the claim topic, keyed by (request, daemon). A
/// claim that is still the best one settle_s after it was published is started: its daemon
/// publishes it again as started and plans. Of two claims on a request the better one
/// (ClaimBeats) has the higher epoch, then is started, then has the higher weight, then the
/// smaller daemon id, so daemons that have seen the same claims agree on the winner whatever
/// the order they arrived in.
///
/// The guarantee: when every claim reaches every daemon within settle_s, each request is
/// started by exactly one daemon per epoch. A claim delivered later than that can make two
/// daemons start it; the worse one sees the better claim and gives its request up
/// (Actions::yield), so exactly one daemon finishes it.
///
/// Takeover. When the liveliness of a daemon is lost (PeerLost), its claims are dropped; each
/// request it had started and not finished goes to the next epoch, and the survivors claim it
/// by the same rule over the daemons still alive (Actions::start with taken_over: the daemon
/// re-queues it from the shared journal and reports the takeover as a phase).
///
/// Thread safety: none (one ClaimBook per daemon, used under the daemon's lock).

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace kaboum::server {

/// The key of a request on the bus (client id, request id).
struct ClaimKey {
  std::string client_id;
  std::string request_id;
  bool operator==(const ClaimKey&) const = default;
  bool operator<(const ClaimKey& o) const {
    return client_id != o.client_id ? client_id < o.client_id : request_id < o.request_id;
  }
};

/// One daemon's claim on a request, as carried by the claim topic (keyed by request and
/// daemon: each daemon writes its own instance).
struct Claim {
  ClaimKey request;
  std::string daemon_id;
  /// 0 for the first claims on a request; one more after each takeover.
  std::uint32_t epoch = 0;
  /// The daemon has started planning the request under this claim.
  bool started = false;
  bool operator==(const Claim&) const = default;
};

/// How long a ClaimBook waits (seconds, the clock of Tick).
struct ClaimOptions {
  /// A claim is started once it has been the best one for this long after it was
  /// published: more than the bus's delivery time between daemons. > 0, default 0.05.
  double settle_s = 0.05;
  /// The daemon ranked k-th claims a request without a claim k x backoff_s after it saw it.
  /// > 0, default 0.2.
  double backoff_s = 0.2;
};

/// The rendezvous weight of `daemon_id` for `request` (a 64-bit mix of both); the same in
/// every process.
std::uint64_t ClaimWeight(const ClaimKey& request, std::string_view daemon_id);

/// Whether claim `a` beats claim `b` on the same request: the higher epoch, then the started
/// one, then the higher ClaimWeight, then the smaller daemon id. A strict weak order.
bool ClaimBeats(const Claim& a, const Claim& b);

/// One daemon's view of the claims on the requests it has seen.
class ClaimBook {
 public:
  /// What Tick asks the daemon to do.
  struct Actions {
    /// Claims to write on the claim topic (this daemon's own, new or now started).
    std::vector<Claim> publish;
    /// Requests to plan now (this daemon won them).
    struct Start {
      ClaimKey request;
      std::uint32_t epoch = 0;
      /// Another daemon had started it and was lost: re-queue from the journal, report the
      /// takeover.
      bool taken_over = false;
    };
    std::vector<Start> start;
    /// Requests this daemon started but lost to a better claim: stop planning them, publish
    /// nothing for them.
    std::vector<ClaimKey> yield;
  };

  /// A book for daemon `self_id`. Throws InvalidArgument for an empty id or an option out of
  /// range.
  explicit ClaimBook(std::string self_id, ClaimOptions options = {});

  /// A daemon (another one) is alive: it takes part in the ranking.
  void PeerAlive(const std::string& daemon_id);
  /// A daemon's liveliness is lost at time `now`: its claims are dropped, and the requests it
  /// had started and not finished go to the next epoch, ranked again from `now` over the
  /// daemons still alive. Its later claims are ignored until PeerAlive says it is back.
  void PeerLost(const std::string& daemon_id, double now);
  /// Whether this daemon claims new requests in its turn (false: its queue is full, it claims
  /// only after every accepting daemon had its turn, and then rejects them).
  void SetAccepting(bool accepting) { accepting_ = accepting; }

  /// A request seen at time `now` (on the bus, or in the shared journal). Seen again: no-op.
  void Offer(const ClaimKey& request, double now);
  /// A claim received from the bus (another daemon's; this daemon's own echo is ignored).
  /// A claim from a daemon not known alive makes it alive. Claims of an older epoch than the
  /// request's current one are ignored.
  void Receive(const Claim& claim);
  /// The request has its verdict (whoever gave it): it is forgotten, and Offer / Receive of
  /// it are ignored until Forget.
  void Finished(const ClaimKey& request);
  /// Drops the memory that `request` finished (when the daemon's retention drops it).
  void Forget(const ClaimKey& request) { finished_.erase(request); }
  /// Whether `request` finished and is not forgotten.
  bool IsFinished(const ClaimKey& request) const { return finished_.count(request) > 0; }

  /// Advances to time `now` (non-decreasing): the claims to publish, requests to start and
  /// requests to give up.
  Actions Tick(double now);

  /// The daemon whose claim on `request` is the best this book has seen, if any.
  std::optional<std::string> Owner(const ClaimKey& request) const;
  /// The daemons alive, this one included, sorted by decreasing weight for `request`.
  std::vector<std::string> Ranking(const ClaimKey& request) const;
  const std::string& self_id() const { return self_; }
  /// Requests seen and not finished.
  std::size_t num_open() const { return open_.size(); }

 private:
  struct Entry {
    bool offered = false;     // the request itself was seen (a claim alone is not enough)
    double seen_at = 0.0;     // when the current epoch's ranking started
    std::uint32_t epoch = 0;  // the current epoch
    std::map<std::string, Claim> claims;  // by daemon, this one's included
    std::optional<double> claimed_at;     // this daemon's claim of this epoch, published then
    bool started = false;                 // this daemon started it in this epoch
    bool taken_over = false;              // the epoch began with a lost owner
    bool yielded = false;                 // this daemon gave it up in this epoch
    bool yield_due = false;               // ... and has not told the daemon yet
  };
  // Starts the next epoch of `entry` at `now`; a start of this daemon's becomes a yield.
  void NextEpoch(Entry& entry, std::uint32_t epoch, double now);
  const Claim* Best(const Entry& entry) const;

  std::string self_;
  ClaimOptions options_;
  bool accepting_ = true;
  double now_ = 0.0;             // the last Tick's (or PeerLost's) time
  std::set<std::string> peers_;  // alive, this daemon excluded
  std::set<std::string> lost_;   // lost and not seen alive since
  std::map<ClaimKey, Entry> open_;
  std::set<ClaimKey> finished_;
};

}  // namespace kaboum::server
