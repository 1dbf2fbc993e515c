#include "kaboum/server/claim.h"

#include <algorithm>
#include <tuple>
#include <utility>

#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"

namespace kaboum::server {

std::uint64_t ClaimWeight(const ClaimKey& request, std::string_view daemon_id) {
  const char zero = '\0';
  ContentHasher h;
  h.Add(request.client_id).Add(&zero, 1).Add(request.request_id).Add(&zero, 1).Add(daemon_id);
  // FNV-1a leaves the bytes hashed last in the low bits only; a SplitMix64 finaliser spreads
  // them over every bit, so the ranking of ids that differ in their last character is fair.
  std::uint64_t z = h.digest();
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

bool ClaimBeats(const Claim& a, const Claim& b) {
  const std::uint64_t wa = ClaimWeight(a.request, a.daemon_id);
  const std::uint64_t wb = ClaimWeight(b.request, b.daemon_id);
  // Greater is better for epoch, started and weight; smaller is better for the id.
  return std::tie(a.epoch, a.started, wa, b.daemon_id) >
         std::tie(b.epoch, b.started, wb, a.daemon_id);
}

ClaimBook::ClaimBook(std::string self_id, ClaimOptions options)
    : self_(std::move(self_id)), options_(options) {
  if (self_.empty()) throw InvalidArgument("ClaimBook: the daemon id is empty");
  if (!(options_.settle_s > 0.0))
    throw InvalidArgument("ClaimBook: settle_s " + std::to_string(options_.settle_s) +
                          ", expected > 0");
  if (!(options_.backoff_s > 0.0))
    throw InvalidArgument("ClaimBook: backoff_s " + std::to_string(options_.backoff_s) +
                          ", expected > 0");
}

void ClaimBook::PeerAlive(const std::string& daemon_id) {
  if (daemon_id == self_) return;
  lost_.erase(daemon_id);
  peers_.insert(daemon_id);
}

void ClaimBook::PeerLost(const std::string& daemon_id, double now) {
  if (daemon_id == self_) return;
  now_ = std::max(now_, now);
  peers_.erase(daemon_id);
  lost_.insert(daemon_id);
  for (auto& [key, entry] : open_) {
    const auto it = entry.claims.find(daemon_id);
    if (it == entry.claims.end()) continue;
    const bool owned = Best(entry) == &it->second && it->second.started;
    entry.claims.erase(it);
    // An owner that started and is gone: the request is taken over in the next epoch. A
    // claim that had not started yet just drops out of the ranking of this epoch.
    if (owned) NextEpoch(entry, entry.epoch + 1, now_);
  }
}

void ClaimBook::Offer(const ClaimKey& request, double now) {
  if (finished_.count(request)) return;
  Entry& entry = open_[request];
  if (entry.offered) return;
  entry.offered = true;
  entry.seen_at = now;
}

void ClaimBook::Receive(const Claim& claim) {
  if (claim.daemon_id == self_ || finished_.count(claim.request) || lost_.count(claim.daemon_id))
    return;
  peers_.insert(claim.daemon_id);
  Entry& entry = open_[claim.request];
  if (claim.epoch < entry.epoch) return;
  // Another daemon saw an owner lost before this one did: follow it to its epoch.
  if (claim.epoch > entry.epoch) NextEpoch(entry, claim.epoch, now_);
  entry.claims[claim.daemon_id] = claim;
}

void ClaimBook::Finished(const ClaimKey& request) {
  open_.erase(request);
  finished_.insert(request);
}

void ClaimBook::NextEpoch(Entry& entry, std::uint32_t epoch, double now) {
  if (entry.started && !entry.yielded) entry.yield_due = true;
  entry.epoch = epoch;
  entry.claims.clear();
  entry.claimed_at.reset();
  entry.started = false;
  entry.yielded = false;
  entry.taken_over = true;
  entry.seen_at = now;
}

const Claim* ClaimBook::Best(const Entry& entry) const {
  const Claim* best = nullptr;
  for (const auto& [id, claim] : entry.claims)
    if (!best || ClaimBeats(claim, *best)) best = &claim;
  return best;
}

ClaimBook::Actions ClaimBook::Tick(double now) {
  now_ = std::max(now_, now);
  Actions actions;
  for (auto& [key, entry] : open_) {
    if (entry.yield_due) {
      actions.yield.push_back(key);
      entry.yield_due = false;
    }
    if (!entry.offered) continue;
    const Claim* best = Best(entry);
    const auto own = entry.claims.find(self_);
    if (own != entry.claims.end()) {
      if (best == &own->second) {
        if (!entry.started && !entry.yielded && now_ >= *entry.claimed_at + options_.settle_s) {
          own->second.started = true;
          entry.started = true;
          actions.publish.push_back(own->second);
          actions.start.push_back({key, entry.epoch, entry.taken_over});
        }
      } else if (entry.started && !entry.yielded) {
        // A better claim arrived after this daemon started (later than settle_s).
        entry.yielded = true;
        entry.started = false;
        actions.yield.push_back(key);
      }
      continue;
    }
    if (best) continue;  // another daemon holds it
    const std::vector<std::string> ranking = Ranking(key);
    const auto rank =
        static_cast<double>(std::find(ranking.begin(), ranking.end(), self_) - ranking.begin());
    const double turn = accepting_ ? rank : static_cast<double>(ranking.size()) + rank;
    if (now_ >= entry.seen_at + turn * options_.backoff_s) {
      Claim claim{key, self_, entry.epoch, false};
      entry.claims[self_] = claim;
      entry.claimed_at = now_;
      actions.publish.push_back(std::move(claim));
    }
  }
  return actions;
}

std::optional<std::string> ClaimBook::Owner(const ClaimKey& request) const {
  const auto it = open_.find(request);
  if (it == open_.end()) return std::nullopt;
  const Claim* best = Best(it->second);
  if (!best) return std::nullopt;
  return best->daemon_id;
}

std::vector<std::string> ClaimBook::Ranking(const ClaimKey& request) const {
  std::vector<std::pair<std::uint64_t, std::string>> ranked;
  ranked.emplace_back(ClaimWeight(request, self_), self_);
  for (const auto& peer : peers_) ranked.emplace_back(ClaimWeight(request, peer), peer);
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<std::string> ids;
  ids.reserve(ranked.size());
  for (auto& r : ranked) ids.push_back(std::move(r.second));
  return ids;
}

}  // namespace kaboum::server
