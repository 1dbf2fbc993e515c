#include "kaboum/protocol/dds.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <thread>

#include "kaboum/common/error.h"
#include "kaboum_wire.h"

namespace kaboum::protocol {
namespace {

[[noreturn]] void Fail(const std::string& what, dds_return_t rc) {
  throw IoError("DDS: " + what + " failed: " + dds_strretcode(rc) + " (" + std::to_string(rc) +
                ")");
}
dds_entity_t Check(dds_entity_t e, const std::string& what) {
  if (e < 0) Fail(what, e);
  return e;
}

// Process-wide registry of the Cyclone domains this process created, so several
// Participants (e.g. daemon + client in one test process) share one domain.
struct DomainRegistry {
  std::mutex mutex;
  std::map<std::uint32_t, std::pair<dds_entity_t, int>> domains;  // id -> (entity, users)
};
DomainRegistry& Domains() {
  static DomainRegistry registry;
  return registry;
}

char* S(const std::string& s) { return const_cast<char*>(s.c_str()); }
std::string F(const char* p) { return p ? std::string(p) : std::string(); }

}  // namespace

bool IsTerminal(RequestState state) {
  return state == RequestState::kSucceeded || state == RequestState::kFailed ||
         state == RequestState::kCancelled || state == RequestState::kRejected;
}

std::string_view ToString(RequestState state) {
  switch (state) {
    case RequestState::kAccepted: return "accepted";
    case RequestState::kPreprocessing: return "preprocessing";
    case RequestState::kPlanning: return "planning";
    case RequestState::kExecuting: return "executing";
    case RequestState::kSucceeded: return "succeeded";
    case RequestState::kFailed: return "failed";
    case RequestState::kCancelled: return "cancelled";
    case RequestState::kRejected: return "rejected";
  }
  return "unknown";
}

std::string_view ToString(StepState state) {
  switch (state) {
    case StepState::kPending: return "pending";
    case StepState::kRunning: return "running";
    case StepState::kSucceeded: return "succeeded";
    case StepState::kFailed: return "failed";
  }
  return "unknown";
}

std::string ProcessSource(const std::string& name) {
  std::random_device rd;
  const std::uint64_t nonce = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(nonce));
  return name + "#" + hex;
}

std::int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// ---------------------------------------------------------------------------------------
// Codecs: one per message, mapping the C++ value to the idlc-generated C struct. Writing
// borrows the C++ strings (no copies); reading copies out of the loaned sample.
namespace internal {

#define KABOUM_CODEC(Msg, Topic, Profile)                                         \
  template <>                                                                     \
  struct Codec<Msg> {                                                             \
    using Wire = kaboum_wire_##Msg;                                               \
    static const dds_topic_descriptor_t* desc() { return &kaboum_wire_##Msg##_desc; } \
    static constexpr const char* kTopic = Topic;                                  \
    static constexpr QosProfile kProfile = Profile;                               \
    static Wire ToWire(const Msg& m);                                             \
    static Msg FromWire(const Wire& w);                                           \
  };

KABOUM_CODEC(PlanRequest, topic::kPlanRequest, QosProfile::kCommand)
KABOUM_CODEC(PlanStatus, topic::kPlanStatus, QosProfile::kState)
KABOUM_CODEC(PlanResult, topic::kPlanResult, QosProfile::kStream)
KABOUM_CODEC(PlanBranch, topic::kPlanBranch, QosProfile::kBranch)
KABOUM_CODEC(SensingUpdate, topic::kSensing, QosProfile::kCommand)
KABOUM_CODEC(ExecutionStatus, topic::kExecutionStatus, QosProfile::kStateLive)
KABOUM_CODEC(Cancel, topic::kCancel, QosProfile::kCommand)
KABOUM_CODEC(SceneChunk, topic::kSceneChunk, QosProfile::kStream)
KABOUM_CODEC(Command, topic::kCommand, QosProfile::kCommand)
KABOUM_CODEC(Reply, topic::kReply, QosProfile::kStream)
#undef KABOUM_CODEC

kaboum_wire_PlanRequest Codec<PlanRequest>::ToWire(const PlanRequest& m) {
  return {S(m.client_id), S(m.request_id), S(m.domain),      S(m.problem),
          S(m.scene_hash), S(m.scene_inline), S(m.options_json)};
}
PlanRequest Codec<PlanRequest>::FromWire(const Wire& w) {
  return {F(w.client_id),  F(w.request_id),   F(w.domain),      F(w.problem),
          F(w.scene_hash), F(w.scene_inline), F(w.options_json)};
}
kaboum_wire_PlanStatus Codec<PlanStatus>::ToWire(const PlanStatus& m) {
  return {S(m.source),    m.slot,          S(m.client_id), S(m.request_id),
          static_cast<int32_t>(m.state),   S(m.phase),     m.progress,
          S(m.reason),    S(m.message),    S(m.stats_json), m.stamp_ns};
}
PlanStatus Codec<PlanStatus>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), static_cast<RequestState>(w.state), F(w.phase),
          w.progress,     F(w.reason),     F(w.message),                       F(w.stats_json),
          w.stamp_ns,     F(w.source),     w.slot};
}
kaboum_wire_PlanResult Codec<PlanResult>::ToWire(const PlanResult& m) {
  return {S(m.source),   m.slot,          S(m.client_id), S(m.request_id),
          m.found,       S(m.plan_json),  S(m.stats_json)};
}
PlanResult Codec<PlanResult>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), w.found, F(w.plan_json), F(w.stats_json),
          F(w.source),    w.slot};
}
kaboum_wire_PlanBranch Codec<PlanBranch>::ToWire(const PlanBranch& m) {
  return {S(m.source),    m.slot,          S(m.client_id),   S(m.request_id),
          m.branch_id,    m.epoch,         S(m.branch_json), S(m.context_json)};
}
PlanBranch Codec<PlanBranch>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id),  w.branch_id,    w.epoch,
          F(w.branch_json), F(w.context_json), F(w.source), w.slot};
}
kaboum_wire_SensingUpdate Codec<SensingUpdate>::ToWire(const SensingUpdate& m) {
  return {S(m.source),  S(m.client_id), S(m.request_id), S(m.node_id),
          S(m.executor_id), S(m.outcome), m.epoch,        S(m.knowledge_json)};
}
SensingUpdate Codec<SensingUpdate>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), F(w.node_id),       F(w.executor_id),
          F(w.outcome),   w.epoch,         F(w.knowledge_json), F(w.source)};
}
kaboum_wire_ExecutionStatus Codec<ExecutionStatus>::ToWire(const ExecutionStatus& m) {
  return {S(m.source),    m.slot,          m.step,          S(m.client_id),
          S(m.request_id), S(m.node_id),   S(m.action),     static_cast<int32_t>(m.state),
          m.progress,     S(m.message),    S(m.world_json), m.stamp_ns};
}
ExecutionStatus Codec<ExecutionStatus>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), F(w.node_id),    F(w.action),
          static_cast<StepState>(w.state), w.progress,      F(w.message),
          F(w.world_json), w.stamp_ns,     F(w.source),     w.slot,
          w.step};
}
kaboum_wire_Cancel Codec<Cancel>::ToWire(const Cancel& m) {
  return {S(m.client_id), S(m.request_id), S(m.reason)};
}
Cancel Codec<Cancel>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), F(w.reason)};
}
kaboum_wire_SceneChunk Codec<SceneChunk>::ToWire(const SceneChunk& m) {
  return {S(m.scene_hash), m.index, m.count, m.total_bytes, S(m.data)};
}
SceneChunk Codec<SceneChunk>::FromWire(const Wire& w) {
  return {F(w.scene_hash), w.index, w.count, w.total_bytes, F(w.data)};
}
kaboum_wire_Command Codec<Command>::ToWire(const Command& m) {
  return {S(m.client_id), S(m.command_id), S(m.verb), S(m.args_json)};
}
Command Codec<Command>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.command_id), F(w.verb), F(w.args_json)};
}
kaboum_wire_Reply Codec<Reply>::ToWire(const Reply& m) {
  return {S(m.source), m.slot, S(m.client_id), S(m.command_id), m.ok, S(m.message),
          S(m.body_json)};
}
Reply Codec<Reply>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.command_id), w.ok, F(w.message), F(w.body_json), F(w.source),
          w.slot};
}

dds_qos_t* MakeQos(QosProfile profile) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(2));
  switch (profile) {
    case QosProfile::kCommand:
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
      break;
    case QosProfile::kState:
    case QosProfile::kStateLive:
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case QosProfile::kStream:
    case QosProfile::kBranch:
      // Every instance (request, branch, chunk) is written once; keep a few per instance
      // so a late joiner sees the whole stream without unbounded writer history.
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 4);
      break;
  }
  if (profile == QosProfile::kBranch || profile == QosProfile::kStateLive) {
    dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, DDS_MSECS(kLivelinessLeaseMs));
  }
  return qos;
}

}  // namespace internal

// ---------------------------------------------------------------------------------------

Participant::Participant(const DdsConfig& config) : domain_id_(config.domain_id) {
  if (config.domain_id > 230) {
    throw InvalidArgument("DDS domain id " + std::to_string(config.domain_id) +
                          " out of range, expected 0..230");
  }
  if (!config.xml.empty()) {
    auto& reg = Domains();
    std::lock_guard lock(reg.mutex);
    auto it = reg.domains.find(domain_id_);
    if (it == reg.domains.end()) {
      const dds_entity_t domain = dds_create_domain(domain_id_, config.xml.c_str());
      if (domain < 0 && domain != DDS_RETCODE_PRECONDITION_NOT_MET) {
        Fail("dds_create_domain(" + std::to_string(domain_id_) + ")", domain);
      }
      reg.domains[domain_id_] = {domain < 0 ? 0 : domain, 1};
    } else {
      ++it->second.second;
    }
    owns_domain_ = true;
  }
  participant_ = dds_create_participant(domain_id_, nullptr, nullptr);
  if (participant_ < 0) {
    const auto rc = participant_;
    participant_ = 0;
    Fail("dds_create_participant(" + std::to_string(domain_id_) + ")", rc);
  }
}

Participant::~Participant() {
  if (participant_ > 0) dds_delete(participant_);
  if (!owns_domain_) return;
  auto& reg = Domains();
  std::lock_guard lock(reg.mutex);
  auto it = reg.domains.find(domain_id_);
  if (it != reg.domains.end() && --it->second.second == 0) {
    if (it->second.first > 0) dds_delete(it->second.first);
    reg.domains.erase(it);
  }
}

dds_entity_t Participant::Topic(const dds_topic_descriptor_t* descriptor, const char* name) {
  std::lock_guard lock(mutex_);
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  const dds_entity_t t =
      Check(dds_create_topic(participant_, descriptor, name, nullptr, nullptr),
            std::string("dds_create_topic(") + name + ")");
  topics_[name] = t;
  return t;
}

template <typename M>
Writer<M>::Writer(Participant& participant) {
  using C = internal::Codec<M>;
  dds_qos_t* qos = internal::MakeQos(C::kProfile);
  writer_ = dds_create_writer(participant.handle(), participant.Topic(C::desc(), C::kTopic),
                              qos, nullptr);
  dds_delete_qos(qos);
  Check(writer_, std::string("dds_create_writer(") + C::kTopic + ")");
}

template <typename M>
Writer<M>::~Writer() {
  if (writer_ > 0) dds_delete(writer_);
}

template <typename M>
void Writer<M>::Write(const M& message) {
  const auto wire = internal::Codec<M>::ToWire(message);
  const dds_return_t rc = dds_write(writer_, &wire);
  if (rc < 0) Fail(std::string("dds_write(") + internal::Codec<M>::kTopic + ")", rc);
}

template <typename M>
void Writer<M>::Dispose(const M& message) {
  const auto wire = internal::Codec<M>::ToWire(message);
  const dds_return_t rc = dds_unregister_instance(writer_, &wire);
  if (rc < 0 && rc != DDS_RETCODE_PRECONDITION_NOT_MET) {
    Fail(std::string("dds_unregister_instance(") + internal::Codec<M>::kTopic + ")", rc);
  }
}

template <typename M>
std::size_t Writer<M>::matched_readers() const {
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(writer_, &st) < 0) return 0;
  return st.current_count;
}

namespace {
// Waits on the entity's own status condition until pred() holds or the timeout passes.
template <typename Pred>
bool WaitForStatus(dds_entity_t entity, std::uint32_t mask, std::chrono::milliseconds timeout,
                   Pred pred) {
  if (pred()) return true;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  dds_set_status_mask(entity, mask);
  const dds_entity_t ws = dds_create_waitset(dds_get_participant(entity));
  if (ws < 0) Fail("dds_create_waitset", ws);
  dds_waitset_attach(ws, entity, entity);
  bool ok = pred();
  while (!ok) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds(0)) break;
    // Bounded slices: a status change that raced with the predicate is still seen.
    const auto slice = std::min<std::chrono::nanoseconds>(left, std::chrono::milliseconds(50));
    dds_waitset_wait(ws, nullptr, 0, slice.count());
    ok = pred();
  }
  dds_delete(ws);
  return ok;
}
}  // namespace

template <typename M>
bool Writer<M>::WaitForReaders(std::size_t count, std::chrono::milliseconds timeout) {
  return WaitForStatus(writer_, DDS_PUBLICATION_MATCHED_STATUS, timeout,
                       [&] { return matched_readers() >= count; });
}

template <typename M>
Reader<M>::Reader(Participant& participant) {
  using C = internal::Codec<M>;
  dds_qos_t* qos = internal::MakeQos(C::kProfile);
  reader_ = dds_create_reader(participant.handle(), participant.Topic(C::desc(), C::kTopic),
                              qos, nullptr);
  dds_delete_qos(qos);
  Check(reader_, std::string("dds_create_reader(") + C::kTopic + ")");
  condition_ = Check(dds_create_readcondition(reader_, DDS_ANY_STATE), "dds_create_readcondition");
  waitset_ = Check(dds_create_waitset(participant.handle()), "dds_create_waitset");
  Check(dds_waitset_attach(waitset_, condition_, reader_), "dds_waitset_attach");
}

template <typename M>
Reader<M>::~Reader() {
  if (waitset_ > 0) dds_delete(waitset_);
  if (reader_ > 0) dds_delete(reader_);
}

template <typename M>
std::vector<M> Reader<M>::Take(std::size_t max_samples) {
  using C = internal::Codec<M>;
  max_samples = std::clamp<std::size_t>(max_samples, 1, 1024);
  std::vector<void*> samples(max_samples, nullptr);
  std::vector<dds_sample_info_t> infos(max_samples);
  const dds_return_t n = dds_take(reader_, samples.data(), infos.data(), max_samples,
                                  static_cast<uint32_t>(max_samples));
  if (n < 0) Fail(std::string("dds_take(") + C::kTopic + ")", n);
  std::vector<M> out;
  out.reserve(static_cast<std::size_t>(n));
  for (dds_return_t i = 0; i < n; ++i) {
    if (infos[static_cast<std::size_t>(i)].valid_data) {
      out.push_back(C::FromWire(*static_cast<const typename C::Wire*>(samples[static_cast<std::size_t>(i)])));
    }
  }
  if (n > 0) dds_return_loan(reader_, samples.data(), n);
  return out;
}

template <typename M>
bool Reader<M>::WaitForData(std::chrono::milliseconds timeout) {
  const dds_return_t n =
      dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(std::max<std::int64_t>(0, timeout.count())));
  return n > 0;
}

template <typename M>
std::size_t Reader<M>::matched_writers() const {
  dds_subscription_matched_status_t st{};
  if (dds_get_subscription_matched_status(reader_, &st) < 0) return 0;
  return st.current_count;
}

template <typename M>
std::size_t Reader<M>::alive_writers() const {
  dds_liveliness_changed_status_t st{};
  if (dds_get_liveliness_changed_status(reader_, &st) < 0) return 0;
  return st.alive_count;
}

template <typename M>
bool Reader<M>::WaitForWriters(std::size_t count, std::chrono::milliseconds timeout) {
  return WaitForStatus(reader_, DDS_SUBSCRIPTION_MATCHED_STATUS, timeout,
                       [&] { return matched_writers() >= count; });
}

#define KABOUM_INSTANTIATE(Msg) \
  template class Writer<Msg>;   \
  template class Reader<Msg>;
KABOUM_INSTANTIATE(PlanRequest)
KABOUM_INSTANTIATE(PlanStatus)
KABOUM_INSTANTIATE(PlanResult)
KABOUM_INSTANTIATE(PlanBranch)
KABOUM_INSTANTIATE(SensingUpdate)
KABOUM_INSTANTIATE(ExecutionStatus)
KABOUM_INSTANTIATE(Cancel)
KABOUM_INSTANTIATE(SceneChunk)
KABOUM_INSTANTIATE(Command)
KABOUM_INSTANTIATE(Reply)
#undef KABOUM_INSTANTIATE

// ---------------------------------------------------------------------------------------

WaitSet::WaitSet(Participant& participant) {
  waitset_ = Check(dds_create_waitset(participant.handle()), "dds_create_waitset");
  guard_ = Check(dds_create_guardcondition(participant.handle()), "dds_create_guardcondition");
  Check(dds_waitset_attach(waitset_, guard_, guard_), "dds_waitset_attach");
}

WaitSet::~WaitSet() {
  if (waitset_ > 0) dds_delete(waitset_);
  if (guard_ > 0) dds_delete(guard_);
}

void WaitSet::AttachCondition(dds_entity_t condition) {
  Check(dds_waitset_attach(waitset_, condition, condition), "dds_waitset_attach");
}

bool WaitSet::Wait(std::chrono::milliseconds timeout) {
  const dds_return_t n =
      dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(std::max<std::int64_t>(0, timeout.count())));
  bool woken = false;
  dds_read_guardcondition(guard_, &woken);
  if (woken) dds_set_guardcondition(guard_, false);
  return n > 0;
}

void WaitSet::Wake() { dds_set_guardcondition(guard_, true); }

// ---------------------------------------------------------------------------------------

std::string LoopbackXml(const std::string& tag, int max_processes) {
  if (max_processes <= 0 || max_processes > 120) {
    throw InvalidArgument("LoopbackXml: max_processes " + std::to_string(max_processes) +
                          " out of range, expected 1..120");
  }
  for (char c : tag) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) {
      throw InvalidArgument("LoopbackXml: discovery tag '" + tag +
                            "' may only contain letters, digits, '-', '_' and '.'");
    }
  }
  std::string xml =
      "<CycloneDDS><Domain id=\"any\"><General>"
      "<Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General>"
      // Receive buffers of 256 KiB instead of Cyclone's 1 MiB: each receive thread fills
      // one and then starts the next, so resident memory saw-toothed by up to 1 MiB per
      // thread with the fill level (the soak's RSS noise, docs/deploy.md, Soak).
      "<Sizing><ReceiveBufferSize>256KiB</ReceiveBufferSize></Sizing>"
      "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
      "<MaxAutoParticipantIndex>" +
      std::to_string(max_processes - 1) +
      "</MaxAutoParticipantIndex>"
      "<Peers><Peer address=\"127.0.0.1\"/></Peers>";
  if (!tag.empty()) xml += "<Tag>" + tag + "</Tag>";
  xml += "</Discovery></Domain></CycloneDDS>";
  return xml;
}

DdsConfig DefaultDdsConfig() {
  DdsConfig config;
  if (const char* d = std::getenv("KABOUM_DDS_DOMAIN"); d && *d) {
    char* end = nullptr;
    const long v = std::strtol(d, &end, 10);
    if (*end != '\0' || v < 0 || v > 230) {
      throw InvalidArgument(std::string("KABOUM_DDS_DOMAIN='") + d +
                            "' is not a domain id, expected an integer 0..230");
    }
    config.domain_id = static_cast<std::uint32_t>(v);
  }
  if (const char* x = std::getenv("KABOUM_DDS_XML"); x && *x) {
    config.xml = x;
  } else if (const char* uri = std::getenv("CYCLONEDDS_URI"); uri && *uri) {
    config.xml.clear();  // Cyclone reads $CYCLONEDDS_URI itself (a deployment's XML)
  } else {
    const char* tag = std::getenv("KABOUM_DDS_TAG");
    config.xml = LoopbackXml(tag ? tag : "");
  }
  return config;
}

}  // namespace kaboum::protocol
