#include <unistd.h>

#include <map>
#include <optional>
#include <random>
#include <set>
#include <thread>

#include "kaboum/client/client.h"
#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"
#include "kaboum/protocol/dds.h"

namespace kaboum::client {
namespace {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::string RandomHex(int digits) {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^
                                          static_cast<std::uint64_t>(::getpid()));
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (int i = 0; i < digits; ++i) out += kHex[rng() % 16];
  return out;
}

std::string DefaultClientId() {
  char host[64] = {};
  ::gethostname(host, sizeof(host) - 1);
  std::string id = host;
  id.append("-").append(std::to_string(::getpid())).append("-").append(RandomHex(6));
  return id;
}

// "<prefix><counter>-<random>" (built with append: GCC 12 warns falsely on operator+ chains).
std::string MakeId(const char* prefix, std::uint64_t counter) {
  std::string id = prefix;
  id.append(std::to_string(counter)).append("-").append(RandomHex(6));
  return id;
}

// The daemons (kaboumd participants) matched with a writer's readers or a reader's writers.
using DaemonSet = std::set<protocol::ParticipantKey>;
template <typename M>
DaemonSet Daemons(const protocol::Writer<M>& writer) {
  return writer.MatchedReaderParticipants(protocol::PeerRole::kDaemon);
}
template <typename M>
DaemonSet Daemons(const protocol::Reader<M>& reader) {
  return reader.MatchedWriterParticipants(protocol::PeerRole::kDaemon);
}
template <typename M>
void AddHandle(const protocol::Writer<M>& w, std::vector<dds_entity_t>& writers,
               std::vector<dds_entity_t>&) {
  writers.push_back(w.handle());
}
template <typename M>
void AddHandle(const protocol::Reader<M>& r, std::vector<dds_entity_t>&,
               std::vector<dds_entity_t>& readers) {
  readers.push_back(r.handle());
}

// The daemons matched with every one of `endpoints` (on its topic, in its direction).
template <typename First, typename... Rest>
std::size_t CommonDaemons(const First& first, const Rest&... rest) {
  DaemonSet common = Daemons(first);
  [[maybe_unused]] const auto keep = [&common](const DaemonSet& other) {
    std::erase_if(common, [&other](const protocol::ParticipantKey& k) { return !other.count(k); });
  };
  (keep(Daemons(rest)), ...);
  return common.size();
}

// Waits until `count` daemons are matched with every one of `endpoints`.
template <typename... E>
bool WaitForCommonDaemons(std::size_t count, std::chrono::milliseconds timeout,
                          const E&... endpoints) {
  std::vector<dds_entity_t> writers, readers;
  (AddHandle(endpoints, writers, readers), ...);
  return protocol::WaitForMatches(writers, readers, timeout,
                                  [&] { return CommonDaemons(endpoints...) >= count; });
}

}  // namespace

struct Client::Impl {
  ClientOptions options;
  protocol::Participant participant;
  // What every request needs; the writers and readers of cancels, commands and scene uploads
  // are made when first used, so a submit matches only these with the daemon and executor.
  protocol::Writer<protocol::PlanRequest> requests{participant};
  protocol::Reader<protocol::PlanStatus> statuses{participant};
  protocol::Reader<protocol::PlanResult> results{participant};
  protocol::Reader<protocol::ExecutionStatus> steps{participant};
  std::optional<protocol::Writer<protocol::Cancel>> cancels;
  std::optional<protocol::Writer<protocol::Command>> commands;
  std::optional<protocol::Writer<protocol::SceneChunk>> chunks;
  std::optional<protocol::Reader<protocol::Reply>> replies;
  protocol::WaitSet waitset{participant};
  std::uint64_t counter = 0;
  // Samples taken while watching one request but belonging to another request of this
  // client (or of the watched owner), kept for a later Watch.
  using Key = std::pair<std::string, std::string>;
  std::map<Key, std::vector<protocol::PlanStatus>> stash_status;
  std::map<Key, std::vector<protocol::PlanResult>> stash_result;
  std::map<Key, std::vector<protocol::ExecutionStatus>> stash_steps;

  explicit Impl(ClientOptions o) : options(std::move(o)), participant(options.dds) {
    if (options.client_id.empty()) options.client_id = DefaultClientId();
    // Watch waits on the topics it takes. Not on replies: Watch never takes them, and a
    // read condition stays triggered while a sample sits in the reader, so a reply to
    // another client's command (the topic is shared) would turn every Wait into a return
    // at once — a busy loop burning a core until the request ends. Command waits on the
    // replies reader's own wait-set.
    waitset.Attach(statuses);
    waitset.Attach(results);
    waitset.Attach(steps);
  }

  template <typename T>
  T& Made(std::optional<T>& endpoint) {
    if (!endpoint) endpoint.emplace(participant);
    return *endpoint;
  }

  // Waits until one daemon is matched with every one of `endpoints`: the daemon's own
  // endpoints, told from other readers of the same topics (a live view, a test) by their
  // role (protocol::PeerRole), and all of one daemon, so what this client sends reaches a
  // daemon whose answers reach this client. Throws Unreachable if none is within the
  // discovery timeout, naming what was missing.
  template <typename First, typename... Rest>
  void NeedDaemon(const char* what, const First& first, const Rest&... rest) {
    if (WaitForCommonDaemons(1, options.discovery_timeout, first, rest...)) return;
    const std::string domain = std::to_string(participant.domain_id());
    const std::string within = std::to_string(options.discovery_timeout.count()) + " ms";
    if (CommonDaemons(first) == 0) {
      throw Unreachable("no kaboumd found on DDS domain " + domain + " within " + within + " (" +
                        what + "); is the daemon running with the same domain and discovery tag?");
    }
    throw Unreachable("kaboumd found on DDS domain " + domain +
                      " but not all of its writers and readers this client needs (" + what +
                      ") matched within " + within +
                      "; nothing was sent (is the DDS configuration's topic permission for "
                      "this client complete?)");
  }
};

Client::Client(ClientOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Client::~Client() = default;

const std::string& Client::client_id() const { return impl_->options.client_id; }

bool Client::WaitForDaemon(std::chrono::milliseconds timeout) { return WaitForDaemons(1, timeout); }

bool Client::WaitForDaemons(std::size_t count, std::chrono::milliseconds timeout) {
  return WaitForCommonDaemons(count, timeout, impl_->requests, impl_->statuses, impl_->results);
}

std::string Client::Submit(const Submission& s) {
  // The request's status and plan are read only by readers the daemon's writers know of. A
  // daemon forgets a finished request after finished_retention others, so a reader matched
  // only after that (a client starved on a loaded host while hundreds of requests finish)
  // would wait for its whole timeout and get nothing. Submit only once they are matched.
  impl_->NeedDaemon("submit", impl_->requests, impl_->statuses, impl_->results);
  protocol::PlanRequest r;
  r.client_id = client_id();
  r.request_id = s.request_id.empty() ? MakeId("r", ++impl_->counter) : s.request_id;
  r.domain = s.domain;
  r.problem = s.problem;
  r.scene_inline = s.scene_inline;
  r.scene_hash = s.scene_hash;
  r.options_json = s.options_json;
  impl_->requests.Write(r);
  return r.request_id;
}

protocol::Reply Client::Command(const std::string& verb, const nlohmann::json& args,
                                std::chrono::milliseconds timeout) {
  auto& commands = impl_->Made(impl_->commands);
  auto& replies = impl_->Made(impl_->replies);
  impl_->NeedDaemon(verb.c_str(), commands, replies);
  protocol::Command c;
  c.client_id = client_id();
  c.command_id = MakeId("c", ++impl_->counter);
  c.verb = verb;
  c.args_json = args.is_null() ? "" : args.dump();
  commands.Write(c);
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    for (auto& r : replies.Take()) {
      if (r.client_id == c.client_id && r.command_id == c.command_id) return r;
    }
    replies.WaitForData(50ms);
  }
  throw Unreachable("kaboumd did not answer command '" + verb + "' within " +
                    std::to_string(timeout.count()) + " ms");
}

std::string Client::PutScene(const std::string& text, std::chrono::milliseconds timeout) {
  auto& chunks = impl_->Made(impl_->chunks);
  impl_->NeedDaemon("scene put", chunks);
  // Chunks first (durable, so the daemon sees them even if it matches late), then the
  // command that asks the daemon to confirm the reassembled scene.
  const std::size_t n =
      std::max<std::size_t>(1, (text.size() + protocol::kChunkBytes - 1) / protocol::kChunkBytes);
  ContentHasher hasher;
  hasher.Add(text);
  std::string hash = hasher.hex();
  for (std::size_t i = 0; i < n; ++i) {
    protocol::SceneChunk c;
    c.scene_hash = hash;
    c.index = static_cast<std::uint32_t>(i);
    c.count = static_cast<std::uint32_t>(n);
    c.total_bytes = text.size();
    c.data = text.substr(i * protocol::kChunkBytes, protocol::kChunkBytes);
    chunks.Write(c);
  }
  const auto reply = Command("scene.put", {{"hash", hash}}, timeout);
  if (!reply.ok) throw InvalidArgument("kaboumd rejected the scene: " + reply.message);
  return hash;
}

void Client::Cancel(const std::string& request_id, const std::string& reason,
                    const std::string& client_id) {
  auto& cancels = impl_->Made(impl_->cancels);
  impl_->NeedDaemon("cancel", cancels);
  cancels.Write({client_id.empty() ? this->client_id() : client_id, request_id, reason});
}

WatchResult Client::Watch(const std::string& request_id, const WatchCallbacks& cb,
                          std::chrono::milliseconds timeout, const std::string& client_id) {
  WatchOptions options;
  options.timeout = timeout;
  options.client_id = client_id;
  return Watch(request_id, cb, options);
}

WatchResult Client::Watch(const std::string& request_id, const WatchCallbacks& cb,
                          const WatchOptions& options) {
  if (options.grace_after_verdict.count() < 0) {
    throw InvalidArgument("Watch: grace_after_verdict is " +
                          std::to_string(options.grace_after_verdict.count()) +
                          " ms, expected >= 0");
  }
  const std::string owner = options.client_id.empty() ? this->client_id() : options.client_id;
  WatchResult out;
  const auto deadline = Clock::now() + options.timeout;
  bool terminal = false;
  bool executed = false;
  Clock::time_point grace_end = Clock::time_point::max();
  const Impl::Key watched{owner, request_id};
  auto keep = [&](const std::string& c, const std::string& r) {
    if (r == request_id && c != owner) ++out.foreign_samples;
    return c == this->client_id() || (c == owner && r == request_id);
  };
  while (true) {
    for (auto& s : impl_->statuses.Take(256)) {
      if (keep(s.client_id, s.request_id))
        impl_->stash_status[{s.client_id, s.request_id}].push_back(std::move(s));
    }
    for (auto& r : impl_->results.Take(64)) {
      if (keep(r.client_id, r.request_id))
        impl_->stash_result[{r.client_id, r.request_id}].push_back(std::move(r));
    }
    for (auto& e : impl_->steps.Take(256)) {
      if (keep(e.client_id, e.request_id))
        impl_->stash_steps[{e.client_id, e.request_id}].push_back(std::move(e));
    }
    if (auto it = impl_->stash_result.find(watched); it != impl_->stash_result.end()) {
      for (auto& r : it->second) {
        out.result = r;
        if (cb.on_result) cb.on_result(r);
      }
      impl_->stash_result.erase(it);
    }
    if (auto it = impl_->stash_steps.find(watched); it != impl_->stash_steps.end()) {
      for (auto& e : it->second) {
        executed = true;
        out.steps[e.node_id] = e;
        out.step_history.push_back(e);
        if (cb.on_step) cb.on_step(e);
      }
      impl_->stash_steps.erase(it);
    }
    if (auto it = impl_->stash_status.find(watched); it != impl_->stash_status.end()) {
      for (auto& s : it->second) {
        out.status_history.push_back(s);
        out.final_status = s;
        // A watcher may see only the last status (durable, last value per request): the
        // daemon's stats say whether the request was handed to the executor.
        if (s.state == protocol::RequestState::kExecuting ||
            s.stats_json.find("\"executed\":true") != std::string::npos) {
          executed = true;
        }
        if (cb.on_status) cb.on_status(s);
        if (protocol::IsTerminal(s.state)) terminal = true;
      }
      impl_->stash_status.erase(it);
    }
    if (terminal) {
      // The verdict, the plan result and the executor's last step travel on different topics
      // (DDS orders samples only within a topic); wait briefly for the others so the caller
      // sees the plan of a succeeded request and every executed step.
      const bool want_result =
          out.final_status.state == protocol::RequestState::kSucceeded && !out.result;
      const bool want_end = executed && !out.steps.count("__end__");
      if (!want_result && !want_end) break;
      if (grace_end == Clock::time_point::max())
        grace_end = Clock::now() + options.grace_after_verdict;
      if (Clock::now() >= grace_end) break;
    }
    if (Clock::now() > deadline) {
      out.timed_out = true;
      break;
    }
    impl_->waitset.Wait(50ms);
  }
  return out;
}

}  // namespace kaboum::client
