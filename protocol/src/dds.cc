#include "kaboum/protocol/dds.h"

#include <dirent.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string_view>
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

// Cyclone reports why a domain or participant could not be created only in its log (the
// call returns a bare DDS_RETCODE_ERROR, e.g. after "Failed to find a free participant
// index"). This sink writes every message to stderr as Cyclone's default sink does and,
// while a LogCapture is alive, also keeps them so that the failure can say why.
struct CapturedLog {
  std::mutex mutex;
  int captures = 0;                   // live LogCapture objects
  std::vector<std::string> messages;  // since the first live capture, at most kMax
  static constexpr std::size_t kMax = 32;
};
CapturedLog& Captured() {
  static CapturedLog log;
  return log;
}
void LogSink(void*, const dds_log_data_t* data) {
  std::fwrite(data->message - data->hdrsize, 1, data->hdrsize + data->size, stderr);
  if (data->size == 0 || data->message[data->size - 1] != '\n') std::fputc('\n', stderr);
  std::fflush(stderr);
  auto& log = Captured();
  std::lock_guard lock(log.mutex);
  if (log.captures == 0 || log.messages.size() >= CapturedLog::kMax) return;
  std::string text(data->message, data->size);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  log.messages.push_back(std::move(text));
}

// Keeps Cyclone's log messages while alive (see LogSink).
class LogCapture {
 public:
  LogCapture() {
    static std::once_flag installed;
    std::call_once(installed, [] { dds_set_log_sink(&LogSink, nullptr); });
    auto& log = Captured();
    std::lock_guard lock(log.mutex);
    if (log.captures++ == 0) log.messages.clear();
  }
  ~LogCapture() {
    auto& log = Captured();
    std::lock_guard lock(log.mutex);
    --log.captures;
  }
  LogCapture(const LogCapture&) = delete;
  LogCapture& operator=(const LogCapture&) = delete;
  std::vector<std::string> messages() const {
    auto& log = Captured();
    std::lock_guard lock(log.mutex);
    return log.messages;
  }
};

// A failed call while creating a domain or participant: DdsResourceError if the return
// code and the captured messages show a shortage, else IoError with the messages.
[[noreturn]] void FailCreating(const std::string& what, dds_return_t rc, const LogCapture& capture,
                               const std::string& xml) {
  const auto messages = capture.messages();
  std::string detail = what + " failed: " + dds_strretcode(rc) + " (" + std::to_string(rc) + ")";
  for (std::size_t i = 0; i < messages.size(); ++i) detail += (i ? "; " : ": ") + messages[i];
  if (auto shortage = DiagnoseDdsFailure(rc, messages, xml)) {
    throw DdsResourceError(std::move(*shortage), detail);
  }
  throw IoError("DDS: " + detail);
}

std::string RlimitText(int resource) {
  rlimit limit{};
  if (::getrlimit(resource, &limit) != 0) return "unknown";
  return limit.rlim_cur == RLIM_INFINITY ? "unlimited" : std::to_string(limit.rlim_cur);
}

// Cyclone crashes (rather than failing) when it cannot open its sockets, so the free file
// descriptors are checked before a domain is created.
std::optional<DdsShortage> FileDescriptorShortage() {
  rlimit limit{};
  if (::getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY)
    return std::nullopt;
  // Cyclone takes the lowest free descriptors: count those in use below the limit.
  long open = 0;
  if (DIR* dir = ::opendir("/proc/self/fd")) {
    while (const dirent* entry = ::readdir(dir)) {
      if (entry->d_name[0] != '.' && std::strtoul(entry->d_name, nullptr, 10) < limit.rlim_cur)
        ++open;
    }
    ::closedir(dir);
    --open;  // the directory's own descriptor
  } else if (errno == EMFILE || errno == ENFILE) {
    open = static_cast<long>(limit.rlim_cur);
  } else {
    return std::nullopt;  // no /proc: let Cyclone try
  }
  const long free = static_cast<long>(limit.rlim_cur) - open;
  if (free >= kDdsDomainFileDescriptors) return std::nullopt;
  return DdsShortage{"file descriptors",
                     "RLIMIT_NOFILE " + std::to_string(limit.rlim_cur) + " with " +
                         std::to_string(open) + " open leaves " +
                         std::to_string(std::max(0L, free)) + " free, a DDS domain needs " +
                         std::to_string(kDdsDomainFileDescriptors),
                     "ulimit -n (LimitNOFILE= in a systemd unit)"};
}

// The last <MaxAutoParticipantIndex> value of an inline configuration; -1 if none.
int ConfiguredMaxAutoIndex(const std::string& xml) {
  const std::string open = "<MaxAutoParticipantIndex>";
  const auto at = xml.rfind(open);
  if (at == std::string::npos) return -1;
  return std::atoi(xml.c_str() + at + open.size());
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

DdsResourceError::DdsResourceError(DdsShortage shortage, const std::string& detail)
    : ResourceExhausted("DDS: out of " + shortage.resource + ": " + shortage.limit +
                        "; raise it with " + shortage.setting + " (" + detail + ")"),
      shortage_(std::move(shortage)) {}

std::optional<DdsShortage> DiagnoseDdsFailure(int return_code,
                                              const std::vector<std::string>& messages,
                                              const std::string& xml) {
  const auto logged = [&](std::string_view needle) {
    return std::any_of(messages.begin(), messages.end(),
                       [&](const std::string& m) { return m.find(needle) != std::string::npos; });
  };
  if (logged("free participant index")) {
    const int max = ConfiguredMaxAutoIndex(xml);
    return DdsShortage{
        "DDS participant indices",
        (max >= 0
             ? std::to_string(max) + " per host and domain (Discovery/MaxAutoParticipantIndex " +
                   std::to_string(max) + ")"
             : std::string(
                   "Discovery/MaxAutoParticipantIndex of the configuration per host and domain")) +
            ", all taken by other kaboumd / kaboum-exec processes",
        "Discovery/MaxAutoParticipantIndex of the Cyclone XML (at most 119; the built-in "
        "configuration has " +
            std::to_string(kMaxServiceProcesses) +
            " indices), or another domain id ($KABOUM_DDS_DOMAIN); clients take no index"};
  }
  if (logged("Too many open files") || logged("can't allocate sock")) {
    return DdsShortage{"file descriptors", "RLIMIT_NOFILE " + RlimitText(RLIMIT_NOFILE),
                       "ulimit -n (LimitNOFILE= in a systemd unit)"};
  }
  if ((logged("thread") || logged("Thread")) &&
      (logged("create") || logged("Resource temporarily unavailable"))) {
    return DdsShortage{"threads", "RLIMIT_NPROC " + RlimitText(RLIMIT_NPROC),
                       "ulimit -u (TasksMax= / LimitNPROC= in a systemd unit)"};
  }
  if (return_code == DDS_RETCODE_OUT_OF_RESOURCES) {
    return DdsShortage{"DDS resources", "Cyclone returned DDS_RETCODE_OUT_OF_RESOURCES",
                       "the Sizing section of the Cyclone XML, or more memory"};
  }
  return std::nullopt;
}

bool IsTerminal(RequestState state) {
  return state == RequestState::kSucceeded || state == RequestState::kFailed ||
         state == RequestState::kCancelled || state == RequestState::kRejected;
}

std::string_view ToString(RequestState state) {
  switch (state) {
    case RequestState::kAccepted:
      return "accepted";
    case RequestState::kPreprocessing:
      return "preprocessing";
    case RequestState::kPlanning:
      return "planning";
    case RequestState::kExecuting:
      return "executing";
    case RequestState::kSucceeded:
      return "succeeded";
    case RequestState::kFailed:
      return "failed";
    case RequestState::kCancelled:
      return "cancelled";
    case RequestState::kRejected:
      return "rejected";
  }
  return "unknown";
}

std::string_view ToString(StepState state) {
  switch (state) {
    case StepState::kPending:
      return "pending";
    case StepState::kRunning:
      return "running";
    case StepState::kSucceeded:
      return "succeeded";
    case StepState::kFailed:
      return "failed";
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

#define KABOUM_CODEC(Msg, Topic, Profile)                                             \
  template <>                                                                         \
  struct Codec<Msg> {                                                                 \
    using Wire = kaboum_wire_##Msg;                                                   \
    static const dds_topic_descriptor_t* desc() { return &kaboum_wire_##Msg##_desc; } \
    static constexpr const char* kTopic = Topic;                                      \
    static constexpr QosProfile kProfile = Profile;                                   \
    static Wire ToWire(const Msg& m);                                                 \
    static Msg FromWire(const Wire& w);                                               \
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
KABOUM_CODEC(Claim, topic::kClaim, QosProfile::kCommand)
#undef KABOUM_CODEC

kaboum_wire_PlanRequest Codec<PlanRequest>::ToWire(const PlanRequest& m) {
  return {S(m.client_id),  S(m.request_id),   S(m.domain),      S(m.problem),
          S(m.scene_hash), S(m.scene_inline), S(m.options_json)};
}
PlanRequest Codec<PlanRequest>::FromWire(const Wire& w) {
  return {F(w.client_id),  F(w.request_id),   F(w.domain),      F(w.problem),
          F(w.scene_hash), F(w.scene_inline), F(w.options_json)};
}
kaboum_wire_PlanStatus Codec<PlanStatus>::ToWire(const PlanStatus& m) {
  return {S(m.source), m.slot,     S(m.client_id), S(m.request_id), static_cast<int32_t>(m.state),
          S(m.phase),  m.progress, S(m.reason),    S(m.message),    S(m.stats_json),
          m.stamp_ns};
}
PlanStatus Codec<PlanStatus>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), static_cast<RequestState>(w.state),
          F(w.phase),     w.progress,      F(w.reason),
          F(w.message),   F(w.stats_json), w.stamp_ns,
          F(w.source),    w.slot};
}
kaboum_wire_PlanResult Codec<PlanResult>::ToWire(const PlanResult& m) {
  return {S(m.source), m.slot,         S(m.client_id), S(m.request_id),
          m.found,     S(m.plan_json), S(m.stats_json)};
}
PlanResult Codec<PlanResult>::FromWire(const Wire& w) {
  return {F(w.client_id),  F(w.request_id), w.found, F(w.plan_json),
          F(w.stats_json), F(w.source),     w.slot};
}
kaboum_wire_PlanBranch Codec<PlanBranch>::ToWire(const PlanBranch& m) {
  return {S(m.source), m.slot,  S(m.client_id),   S(m.request_id),
          m.branch_id, m.epoch, S(m.branch_json), S(m.context_json)};
}
PlanBranch Codec<PlanBranch>::FromWire(const Wire& w) {
  return {F(w.client_id),   F(w.request_id),   w.branch_id, w.epoch,
          F(w.branch_json), F(w.context_json), F(w.source), w.slot};
}
kaboum_wire_SensingUpdate Codec<SensingUpdate>::ToWire(const SensingUpdate& m) {
  return {S(m.source),      S(m.client_id), S(m.request_id), S(m.node_id),
          S(m.executor_id), S(m.outcome),   m.epoch,         S(m.knowledge_json)};
}
SensingUpdate Codec<SensingUpdate>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), F(w.node_id),        F(w.executor_id),
          F(w.outcome),   w.epoch,         F(w.knowledge_json), F(w.source)};
}
kaboum_wire_ExecutionStatus Codec<ExecutionStatus>::ToWire(const ExecutionStatus& m) {
  return {S(m.source),     m.slot,       m.step,          S(m.client_id),
          S(m.request_id), S(m.node_id), S(m.action),     static_cast<int32_t>(m.state),
          m.progress,      S(m.message), S(m.world_json), m.stamp_ns};
}
ExecutionStatus Codec<ExecutionStatus>::FromWire(const Wire& w) {
  return {F(w.client_id),
          F(w.request_id),
          F(w.node_id),
          F(w.action),
          static_cast<StepState>(w.state),
          w.progress,
          F(w.message),
          F(w.world_json),
          w.stamp_ns,
          F(w.source),
          w.slot,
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
  return {S(m.source), m.slot, S(m.client_id), S(m.command_id), m.ok, S(m.message), S(m.body_json)};
}
Reply Codec<Reply>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.command_id), w.ok, F(w.message), F(w.body_json), F(w.source), w.slot};
}

kaboum_wire_Claim Codec<Claim>::ToWire(const Claim& m) {
  return {S(m.source), S(m.client_id), S(m.request_id), m.epoch, m.started};
}
Claim Codec<Claim>::FromWire(const Wire& w) {
  return {F(w.client_id), F(w.request_id), w.epoch, w.started, F(w.source)};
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

Participant::Participant(const DdsConfig& config, PeerRole role)
    : domain_id_(config.domain_id), role_(role) {
  if (config.domain_id > 230) {
    throw InvalidArgument("DDS domain id " + std::to_string(config.domain_id) +
                          " out of range, expected 0..230");
  }
  LogCapture capture;
  auto& reg = Domains();
  {
    std::lock_guard lock(reg.mutex);
    auto it = reg.domains.find(domain_id_);
    if (it == reg.domains.end()) {
      if (auto shortage = FileDescriptorShortage()) {
        throw DdsResourceError(std::move(*shortage),
                               "before dds_create_domain(" + std::to_string(domain_id_) + ")");
      }
    }
    if (!config.xml.empty()) {
      if (it == reg.domains.end()) {
        const dds_entity_t domain = dds_create_domain(domain_id_, config.xml.c_str());
        if (domain < 0 && domain != DDS_RETCODE_PRECONDITION_NOT_MET) {
          FailCreating("dds_create_domain(" + std::to_string(domain_id_) + ")", domain, capture,
                       config.xml);
        }
        reg.domains[domain_id_] = {domain < 0 ? 0 : domain, 1};
      } else {
        ++it->second.second;
      }
      owns_domain_ = true;
    }
  }
  participant_ = dds_create_participant(domain_id_, nullptr, nullptr);
  if (participant_ < 0) {
    const auto rc = participant_;
    participant_ = 0;
    if (owns_domain_) {
      // The destructor does not run: give back the registry reference taken above.
      std::lock_guard lock(reg.mutex);
      auto it = reg.domains.find(domain_id_);
      if (it != reg.domains.end() && --it->second.second == 0) {
        if (it->second.first > 0) dds_delete(it->second.first);
        reg.domains.erase(it);
      }
    }
    FailCreating("dds_create_participant(" + std::to_string(domain_id_) + ")", rc, capture,
                 config.xml);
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
  const dds_entity_t t = Check(dds_create_topic(participant_, descriptor, name, nullptr, nullptr),
                               std::string("dds_create_topic(") + name + ")");
  topics_[name] = t;
  return t;
}

namespace {
constexpr std::string_view kDaemonRoleData = "kaboum-role=daemon";

// The USER_DATA an endpoint of a participant of `role` carries (PeerRole).
void SetRole(dds_qos_t* qos, PeerRole role) {
  if (role == PeerRole::kDaemon)
    dds_qset_userdata(qos, kDaemonRoleData.data(), kDaemonRoleData.size());
}

bool HasRole(const dds_builtintopic_endpoint_t& endpoint, PeerRole role) {
  void* data = nullptr;
  std::size_t size = 0;
  const bool has = endpoint.qos != nullptr && dds_qget_userdata(endpoint.qos, &data, &size);
  const bool daemon =
      has && std::string_view(static_cast<const char*>(data), size) == kDaemonRoleData;
  dds_free(data);
  return role == PeerRole::kDaemon ? daemon : !daemon;
}

// The participants of `role` among the endpoints matched with `entity`: `handles` lists
// them (dds_get_matched_subscriptions / _publications), `data` describes one.
template <typename Handles, typename Data>
std::set<ParticipantKey> MatchedParticipants(dds_entity_t entity, PeerRole role, Handles handles,
                                             Data data) {
  std::vector<dds_instance_handle_t> matched(8);
  dds_return_t n = handles(entity, matched.data(), matched.size());
  if (n > static_cast<dds_return_t>(matched.size())) {
    matched.resize(static_cast<std::size_t>(n));
    n = handles(entity, matched.data(), matched.size());
  }
  std::set<ParticipantKey> out;
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, static_cast<dds_return_t>(matched.size()));
       ++i) {
    dds_builtintopic_endpoint_t* e = data(entity, matched[static_cast<std::size_t>(i)]);
    if (e == nullptr) continue;  // unmatched meanwhile
    if (HasRole(*e, role)) {
      ParticipantKey key{};
      std::copy(std::begin(e->participant_key.v), std::end(e->participant_key.v), key.begin());
      out.insert(key);
    }
    dds_builtintopic_free_endpoint(e);
  }
  return out;
}
}  // namespace

template <typename M>
Writer<M>::Writer(Participant& participant) {
  using C = internal::Codec<M>;
  dds_qos_t* qos = internal::MakeQos(C::kProfile);
  SetRole(qos, participant.role());
  writer_ = dds_create_writer(participant.handle(), participant.Topic(C::desc(), C::kTopic), qos,
                              nullptr);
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
std::set<ParticipantKey> Writer<M>::MatchedReaderParticipants(PeerRole role) const {
  return MatchedParticipants(writer_, role, &dds_get_matched_subscriptions,
                             &dds_get_matched_subscription_data);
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
Reader<M>::Reader(Participant& participant, std::uint32_t keep_last) {
  using C = internal::Codec<M>;
  dds_qos_t* qos = internal::MakeQos(C::kProfile);
  if (keep_last > 0) dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, static_cast<int32_t>(keep_last));
  SetRole(qos, participant.role());
  reader_ = dds_create_reader(participant.handle(), participant.Topic(C::desc(), C::kTopic), qos,
                              nullptr);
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
      out.push_back(
          C::FromWire(*static_cast<const typename C::Wire*>(samples[static_cast<std::size_t>(i)])));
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
std::set<ParticipantKey> Reader<M>::MatchedWriterParticipants(PeerRole role) const {
  return MatchedParticipants(reader_, role, &dds_get_matched_publications,
                             &dds_get_matched_publication_data);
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
KABOUM_INSTANTIATE(Claim)
#undef KABOUM_INSTANTIATE

bool WaitForMatches(const std::vector<dds_entity_t>& writers,
                    const std::vector<dds_entity_t>& readers, std::chrono::milliseconds timeout,
                    const std::function<bool()>& ready) {
  if (ready()) return true;
  const dds_entity_t any = !writers.empty()   ? writers.front()
                           : !readers.empty() ? readers.front()
                                              : 0;
  if (any <= 0) return false;
  const dds_entity_t ws = dds_create_waitset(dds_get_participant(any));
  if (ws < 0) Fail("dds_create_waitset", ws);
  for (const dds_entity_t w : writers) {
    dds_set_status_mask(w, DDS_PUBLICATION_MATCHED_STATUS);
    dds_waitset_attach(ws, w, w);
  }
  for (const dds_entity_t r : readers) {
    dds_set_status_mask(r, DDS_SUBSCRIPTION_MATCHED_STATUS);
    dds_waitset_attach(ws, r, r);
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  bool ok = ready();
  while (!ok) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds(0)) break;
    // Bounded slices: a match that raced with the check is still seen. Reading a matched
    // status resets its trigger, so the wait blocks again until the next change.
    const auto slice = std::min<std::chrono::nanoseconds>(left, std::chrono::milliseconds(50));
    dds_waitset_wait(ws, nullptr, 0, slice.count());
    for (const dds_entity_t w : writers) {
      dds_publication_matched_status_t st{};
      dds_get_publication_matched_status(w, &st);
    }
    for (const dds_entity_t r : readers) {
      dds_subscription_matched_status_t st{};
      dds_get_subscription_matched_status(r, &st);
    }
    ok = ready();
  }
  dds_delete(ws);
  return ok;
}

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

namespace {
// Cyclone's elements for a client: no participant index, and the services' index range,
// which is also the range of ports a peer without a port expands to (indices
// 0..MaxAutoParticipantIndex-1, the same range "auto" picks from). A service announces
// itself only to those ports, so a client started before the daemon (or watching across a
// daemon restart) finds it at its own next announcement: every second, not every 8 s (the
// default for a 10 s lease).
std::string ClientDiscoveryElements(int max_services) {
  return "<ParticipantIndex>none</ParticipantIndex><MaxAutoParticipantIndex>" +
         std::to_string(max_services) + "</MaxAutoParticipantIndex><SPDPInterval>1s</SPDPInterval>";
}
}  // namespace

std::string ClientDiscoveryXml() {
  return "<CycloneDDS><Domain id=\"any\"><Discovery>" +
         ClientDiscoveryElements(kMaxServiceProcesses) + "</Discovery></Domain></CycloneDDS>";
}

std::string LoopbackXml(const std::string& tag, DdsRole role, int max_services) {
  if (max_services <= 0 || max_services > 119) {
    throw InvalidArgument("LoopbackXml: max_services " + std::to_string(max_services) +
                          " out of range, expected 1..119");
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
      "<Sizing><ReceiveBufferSize>256KiB</ReceiveBufferSize></Sizing><Discovery>";
  xml += role == DdsRole::kClient
             ? ClientDiscoveryElements(max_services)
             : "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>" +
                   std::to_string(max_services) + "</MaxAutoParticipantIndex>";
  xml += "<Peers><Peer address=\"127.0.0.1\"/></Peers>";
  if (!tag.empty()) xml += "<Tag>" + tag + "</Tag>";
  xml += "</Discovery></Domain></CycloneDDS>";
  return xml;
}

DdsConfig DefaultDdsConfig(DdsRole role) {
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
  const bool client = role == DdsRole::kClient;
  if (const char* x = std::getenv("KABOUM_DDS_XML"); x && *x) {
    config.xml = client ? std::string(x) + "," + ClientDiscoveryXml() : std::string(x);
  } else if (const char* uri = std::getenv("CYCLONEDDS_URI"); uri && *uri) {
    // A deployment's file, shared by every role; a service lets Cyclone read it itself.
    config.xml = client ? std::string(uri) + "," + ClientDiscoveryXml() : std::string();
  } else {
    const char* tag = std::getenv("KABOUM_DDS_TAG");
    config.xml = LoopbackXml(tag ? tag : "", role);
  }
  return config;
}

}  // namespace kaboum::protocol
