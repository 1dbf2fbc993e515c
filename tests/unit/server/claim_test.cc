#include "kaboum/server/claim.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "kaboum/common/error.h"

namespace kaboum::server {
namespace {

ClaimKey Key(int client, int request) {
  return {"client" + std::to_string(client), "r" + std::to_string(request)};
}

// A request for which daemon `better` outweighs daemon `worse`.
ClaimKey KeyWhere(const std::string& better, const std::string& worse) {
  for (int i = 0;; ++i)
    if (ClaimWeight(Key(0, i), better) > ClaimWeight(Key(0, i), worse)) return Key(0, i);
}

// Daemons exchanging claims over a simulated bus: each message (a request offered, a claim,
// a verdict, a lost liveliness) reaches each live daemon after its own random delay; every
// daemon ticks every 10 ms; a started request reaches its verdict after its plan time,
// unless its daemon gave it up or died. Records who started and who finished what.
class Bus {
 public:
  struct Start {
    int daemon;
    std::uint32_t epoch;
    bool taken_over;
  };

  Bus(int daemons, std::uint32_t seed, double max_delay_s, ClaimOptions options = {})
      : rng_(seed), max_delay_s_(max_delay_s) {
    for (int d = 0; d < daemons; ++d) {
      books_.push_back(std::make_unique<ClaimBook>("kaboumd-" + std::to_string(d), options));
      alive_.push_back(true);
    }
    for (auto& a : books_)
      for (auto& b : books_) a->PeerAlive(b->self_id());
  }

  ClaimBook& book(int d) { return *books_[static_cast<std::size_t>(d)]; }
  double now() const { return now_; }

  // The request is submitted at time `at`, planning it takes `plan_s`.
  void Submit(const ClaimKey& key, double at, double plan_s) {
    plan_s_[key] = plan_s;
    for (int d = 0; d < Size(); ++d)
      Post(at + Delay(), [this, d, key] { book(d).Offer(key, now_); });
  }
  // Daemon `d` dies at `at`; the others notice after `lease_s`.
  void Kill(int d, double at, double lease_s) {
    Post(at, [this, d, lease_s] {
      alive_[static_cast<std::size_t>(d)] = false;
      for (int o = 0; o < Size(); ++o)
        if (o != d)
          Post(now_ + lease_s, [this, o, d] { book(o).PeerLost(book(d).self_id(), now_); });
    });
  }

  void RunUntil(double end) {
    for (; now_ <= end; now_ += 0.01) {
      while (!events_.empty() && events_.begin()->first <= now_) {
        auto event = std::move(events_.begin()->second);
        events_.erase(events_.begin());
        event();
      }
      for (int d = 0; d < Size(); ++d)
        if (alive_[static_cast<std::size_t>(d)]) Apply(d, book(d).Tick(now_));
    }
  }

  const std::map<ClaimKey, std::vector<Start>>& starts() const { return starts_; }
  const std::map<ClaimKey, std::vector<int>>& verdicts() const { return verdicts_; }

 private:
  int Size() const { return static_cast<int>(books_.size()); }
  double Delay() { return std::uniform_real_distribution<double>(0.0, max_delay_s_)(rng_); }
  void Post(double at, std::function<void()> event) { events_.emplace(at, std::move(event)); }
  // Delivers to every live daemon but `from`.
  void Broadcast(int from, const std::function<void(ClaimBook&)>& deliver) {
    for (int o = 0; o < Size(); ++o)
      if (o != from)
        Post(now_ + Delay(), [this, o, deliver] {
          if (alive_[static_cast<std::size_t>(o)]) deliver(book(o));
        });
  }

  void Apply(int d, const ClaimBook::Actions& actions) {
    for (const Claim& c : actions.publish) Broadcast(d, [c](ClaimBook& b) { b.Receive(c); });
    for (const auto& s : actions.start) {
      starts_[s.request].push_back({d, s.epoch, s.taken_over});
      const int run = ++runs_[{d, s.request}];
      Post(now_ + plan_s_.at(s.request), [this, d, key = s.request, run] {
        if (!alive_[static_cast<std::size_t>(d)] || runs_[{d, key}] != run) return;
        verdicts_[key].push_back(d);
        book(d).Finished(key);
        Broadcast(d, [key](ClaimBook& b) { b.Finished(key); });
      });
    }
    for (const auto& key : actions.yield) ++runs_[{d, key}];  // its verdict never comes
  }

  std::mt19937 rng_;
  double max_delay_s_;
  double now_ = 0.0;
  std::vector<std::unique_ptr<ClaimBook>> books_;
  std::vector<bool> alive_;
  std::multimap<double, std::function<void()>> events_;
  std::map<ClaimKey, double> plan_s_;
  std::map<std::pair<int, ClaimKey>, int> runs_;
  std::map<ClaimKey, std::vector<Start>> starts_;
  std::map<ClaimKey, std::vector<int>> verdicts_;
};

// 300 requests of 30 clients over three daemons whose claims arrive within settle_s: each
// request is started exactly once and gets one verdict, and each daemon plans at least 20 %
// of them (seeded delays and plan times, several seeds).
TEST(ClaimBook, ThreeDaemonsPlanEachRequestOnceAndShareTheLoad) {
  for (std::uint32_t seed : {1u, 2u, 3u, 4u}) {
    std::mt19937 rng(seed);
    Bus bus(3, seed, 0.04);
    std::uniform_real_distribution<double> at(0.0, 2.0), plan(0.01, 0.3);
    for (int c = 0; c < 30; ++c)
      for (int r = 0; r < 10; ++r) bus.Submit(Key(c, r), at(rng), plan(rng));
    bus.RunUntil(6.0);
    ASSERT_EQ(bus.starts().size(), 300u) << "seed " << seed;
    std::vector<int> per_daemon(3, 0);
    for (const auto& [key, starts] : bus.starts()) {
      ASSERT_EQ(starts.size(), 1u) << key.client_id << "/" << key.request_id << " seed " << seed;
      EXPECT_EQ(starts[0].epoch, 0u);
      EXPECT_FALSE(starts[0].taken_over);
      ++per_daemon[static_cast<std::size_t>(starts[0].daemon)];
      ASSERT_EQ(bus.verdicts().at(key).size(), 1u);
    }
    for (int d = 0; d < 3; ++d)
      EXPECT_GE(per_daemon[static_cast<std::size_t>(d)], 60) << "daemon " << d << " seed " << seed;
    for (int d = 0; d < 3; ++d) EXPECT_EQ(bus.book(d).num_open(), 0u);
  }
}

// A daemon killed while it plans loses none of its requests: every one of the 300 gets
// exactly one verdict; each request the dead daemon had started without a verdict is started
// again by exactly one survivor, in epoch 1, as a takeover; no request is started twice in
// one epoch.
TEST(ClaimBook, SurvivorsTakeOverTheRequestsOfAKilledDaemon) {
  for (std::uint32_t seed : {7u, 8u, 9u}) {
    std::mt19937 rng(seed);
    Bus bus(3, seed, 0.04);
    std::uniform_real_distribution<double> at(0.0, 2.0), plan(0.05, 0.6);
    for (int c = 0; c < 30; ++c)
      for (int r = 0; r < 10; ++r) bus.Submit(Key(c, r), at(rng), plan(rng));
    bus.Kill(1, 1.0, 0.3);
    bus.RunUntil(8.0);
    int taken_over = 0;
    for (int c = 0; c < 30; ++c)
      for (int r = 0; r < 10; ++r) {
        const ClaimKey key = Key(c, r);
        ASSERT_EQ(bus.verdicts().count(key), 1u) << key.client_id << "/" << key.request_id;
        const auto& verdicts = bus.verdicts().at(key);
        ASSERT_EQ(verdicts.size(), 1u);
        const auto& starts = bus.starts().at(key);
        std::map<std::uint32_t, int> per_epoch;
        for (const auto& s : starts) ++per_epoch[s.epoch];
        for (const auto& [epoch, n] : per_epoch) EXPECT_EQ(n, 1) << "epoch " << epoch;
        if (starts.size() == 2) {
          EXPECT_EQ(starts[0].daemon, 1);
          EXPECT_NE(starts[1].daemon, 1);
          EXPECT_EQ(starts[1].epoch, 1u);
          EXPECT_TRUE(starts[1].taken_over);
          EXPECT_EQ(verdicts[0], starts[1].daemon);
          ++taken_over;
        } else {
          ASSERT_EQ(starts.size(), 1u);
          EXPECT_EQ(verdicts[0], starts[0].daemon);
        }
      }
    EXPECT_GT(taken_over, 0) << "seed " << seed << ": the kill hit no running request";
  }
}

// Every daemon that has seen the same claims names the same owner, whatever the order they
// arrived in: the higher epoch, then the started claim, then the higher weight wins.
TEST(ClaimBook, OwnerDoesNotDependOnArrivalOrder) {
  const std::vector<std::string> ids = {"a", "b", "c", "d"};
  std::mt19937 rng(42);
  for (int i = 0; i < 50; ++i) {
    const ClaimKey key = Key(i, i);
    std::vector<Claim> claims;
    for (const auto& id : ids)
      claims.push_back({key, id, static_cast<std::uint32_t>(rng() % 2), rng() % 2 == 0});
    std::optional<std::string> first;
    for (int order = 0; order < 6; ++order) {
      std::shuffle(claims.begin(), claims.end(), rng);
      ClaimBook observer("observer");
      observer.Offer(key, 0.0);
      for (const auto& c : claims) observer.Receive(c);
      const auto owner = observer.Owner(key);
      ASSERT_TRUE(owner.has_value());
      if (!first) first = owner;
      EXPECT_EQ(owner, first);
    }
    const Claim* best = &claims[0];
    for (const auto& c : claims)
      if (ClaimBeats(c, *best)) best = &c;
    EXPECT_EQ(*first, best->daemon_id);
  }
  const ClaimKey key = KeyWhere("b", "a");
  EXPECT_TRUE(ClaimBeats({key, "a", 1, false}, {key, "b", 0, true}));
  EXPECT_TRUE(ClaimBeats({key, "a", 0, true}, {key, "b", 0, false}));
  EXPECT_TRUE(ClaimBeats({key, "b", 0, false}, {key, "a", 0, false}));
  EXPECT_FALSE(ClaimBeats({key, "a", 0, false}, {key, "a", 0, false}));
}

// Claims that cross on the bus: the first-ranked daemon claims at once, the second only
// after backoff_s without a claim; if both start (a claim delayed beyond settle_s), the worse
// one gives its request up as soon as it sees the better started claim.
TEST(ClaimBook, RankedTurnsAndALateBetterClaimMakesTheWorseYield) {
  ClaimBook a("a"), b("b");
  a.PeerAlive("b");
  b.PeerAlive("a");
  const ClaimKey key = KeyWhere("b", "a");
  EXPECT_EQ(a.Ranking(key), (std::vector<std::string>{"b", "a"}));
  a.Offer(key, 0.0);
  b.Offer(key, 0.0);
  const auto b0 = b.Tick(0.0);
  ASSERT_EQ(b0.publish.size(), 1u);          // first-ranked: claims at once
  EXPECT_TRUE(a.Tick(0.1).publish.empty());  // second: waits for backoff_s
  const auto b1 = b.Tick(0.06);              // settled: starts
  ASSERT_EQ(b1.start.size(), 1u);
  ASSERT_EQ(b1.publish.size(), 1u);
  EXPECT_TRUE(b1.publish[0].started);
  // b's claims never reached a: a claims in its turn and starts.
  const auto a0 = a.Tick(0.2);
  ASSERT_EQ(a0.publish.size(), 1u);
  ASSERT_EQ(a.Tick(0.26).start.size(), 1u);
  // Now the messages arrive: b's started claim (greater weight) beats a's started one.
  a.Receive(b1.publish[0]);
  b.Receive({key, "a", 0, true});
  const auto a1 = a.Tick(0.3);
  ASSERT_EQ(a1.yield, std::vector<ClaimKey>{key});
  EXPECT_TRUE(b.Tick(0.3).yield.empty());
  EXPECT_EQ(a.Owner(key), "b");
  EXPECT_EQ(b.Owner(key), "b");
}

// A daemon that is not accepting (its queue is full) lets every accepting daemon have its
// turn first; alone, it still claims (and then rejects the request itself).
TEST(ClaimBook, NotAcceptingDaemonClaimsLast) {
  ClaimBook a("a");
  a.PeerAlive("b");
  const ClaimKey key = KeyWhere("a", "b");
  a.SetAccepting(false);
  a.Offer(key, 0.0);
  EXPECT_TRUE(a.Tick(0.0).publish.empty());
  EXPECT_TRUE(a.Tick(0.35).publish.empty());   // b's turn: 0.2
  EXPECT_EQ(a.Tick(0.41).publish.size(), 1u);  // its own turn: 2 daemons + rank 0
}

// A verdict ends a request for good: a replayed offer or a late claim does not bring it back,
// until the daemon forgets it.
TEST(ClaimBook, FinishedRequestsStayFinished) {
  ClaimBook a("a");
  const ClaimKey key = Key(1, 1);
  a.Offer(key, 0.0);
  EXPECT_EQ(a.Tick(0.0).publish.size(), 1u);
  a.Finished(key);
  a.Offer(key, 1.0);
  a.Receive({key, "b", 0, false});
  EXPECT_EQ(a.num_open(), 0u);
  EXPECT_TRUE(a.Tick(2.0).publish.empty());
  a.Forget(key);
  a.Offer(key, 3.0);
  EXPECT_EQ(a.num_open(), 1u);
}

// A claim of a later epoch from a peer (it saw the owner lost first) moves the request to
// that epoch: a daemon that had started it in the old epoch (it was wrongly thought dead)
// gives it up; claims of a lost daemon are ignored until it is alive again.
TEST(ClaimBook, LaterEpochWinsAndLostDaemonsAreIgnored) {
  ClaimBook a("a");
  a.PeerAlive("b");
  const ClaimKey key = KeyWhere("a", "b");
  a.Offer(key, 0.0);
  a.Tick(0.0);
  ASSERT_EQ(a.Tick(0.1).start.size(), 1u);
  a.Receive({key, "b", 1, false});
  EXPECT_EQ(a.Tick(0.2).yield, std::vector<ClaimKey>{key});
  EXPECT_EQ(a.Owner(key), "b");
  a.PeerLost("b", 0.3);
  a.Receive({key, "b", 1, true});
  EXPECT_EQ(a.Owner(key), std::nullopt);
  const auto again = a.Tick(0.3);  // b was not started: a claims in epoch 1
  ASSERT_EQ(again.publish.size(), 1u);
  EXPECT_EQ(again.publish[0].epoch, 1u);
  const auto started = a.Tick(0.4);
  ASSERT_EQ(started.start.size(), 1u);
  EXPECT_TRUE(started.start[0].taken_over);
}

// Bad options and an empty id are refused with the value and what was expected.
TEST(ClaimBook, RejectsBadOptions) {
  EXPECT_THROW(ClaimBook{""}, InvalidArgument);
  try {
    const ClaimBook book("a", {0.0, 0.2});
    FAIL() << book.self_id();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("settle_s 0.000000, expected > 0"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW((ClaimBook{"a", {0.05, -1.0}}), InvalidArgument);
}

}  // namespace
}  // namespace kaboum::server
