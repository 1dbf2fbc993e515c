#pragma once
/// @file
/// Topic names, QoS profiles and DDS domain configuration of the KABouM protocol: the one
/// place that says how each message travels.
///
/// | topic                    | message         | profile                               |
/// |--------------------------|-----------------|---------------------------------------|
/// | kaboum/plan_request      | PlanRequest     | kCommand  (reliable, volatile, keep all) |
/// | kaboum/cancel            | Cancel          | kCommand                              |
/// | kaboum/command           | Command         | kCommand                              |
/// | kaboum/sensing           | SensingUpdate   | kCommand                              |
/// | kaboum/reply             | Reply           | kStream   (reliable, transient local, keep all) |
/// | kaboum/plan_status       | PlanStatus      | kState    (reliable, transient local, last value
/// per key) | | kaboum/execution_status  | ExecutionStatus | kStateLive (kState + liveliness lease:
/// the daemon notices a lost executor) | | kaboum/plan_result       | PlanResult      | kStream |
/// | kaboum/plan_branch       | PlanBranch      | kBranch   (kStream + liveliness lease: the
/// executor stops when the daemon disappears) | | kaboum/scene_chunk       | SceneChunk      |
/// kStream                               |
/// | kaboum/claim             | Claim           | kCommand (daemon to daemons: claims and
/// heartbeats of several kaboumd on one domain, docs/deploy.md, Several daemons) |

#include <cstdint>
#include <string>

namespace kaboum::protocol {

namespace topic {
inline constexpr const char* kPlanRequest = "kaboum/plan_request";
inline constexpr const char* kCancel = "kaboum/cancel";
inline constexpr const char* kCommand = "kaboum/command";
inline constexpr const char* kSensing = "kaboum/sensing";
inline constexpr const char* kReply = "kaboum/reply";
inline constexpr const char* kPlanStatus = "kaboum/plan_status";
inline constexpr const char* kExecutionStatus = "kaboum/execution_status";
inline constexpr const char* kPlanResult = "kaboum/plan_result";
inline constexpr const char* kPlanBranch = "kaboum/plan_branch";
inline constexpr const char* kSceneChunk = "kaboum/scene_chunk";
inline constexpr const char* kClaim = "kaboum/claim";
}  // namespace topic

/// How a topic's samples travel (see the table above).
enum class QosProfile {
  kCommand,    ///< RELIABLE, VOLATILE, KEEP_ALL: each sample is an order to act once
  kState,      ///< RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1: late joiners see current state
  kStream,     ///< RELIABLE, TRANSIENT_LOCAL, KEEP_ALL: late joiners see the whole stream
  kBranch,     ///< kStream + AUTOMATIC liveliness with kLivelinessLeaseMs
  kStateLive,  ///< kState + AUTOMATIC liveliness with kLivelinessLeaseMs
};

/// Liveliness lease of the daemon's branch writer and the executor's status writer: an
/// executor whose daemon has been silent this long stops the robot; a daemon whose executor
/// has been silent this long marks the executing requests "executor_lost".
inline constexpr std::int64_t kLivelinessLeaseMs = 1000;

/// Payloads larger than this travel as SceneChunk samples of at most this many bytes.
inline constexpr std::size_t kChunkBytes = std::size_t{64} * 1024;

/// Which DDS domain a process joins and how Cyclone DDS is configured.
struct DdsConfig {
  /// DDS domain id, 0..230 (Cyclone derives UDP ports from it: 7400 + 250 * id + ...).
  std::uint32_t domain_id = 0;
  /// Cyclone XML configuration (an inline <CycloneDDS> document). Empty: Cyclone's own
  /// configuration ($CYCLONEDDS_URI or its built-in defaults).
  std::string xml;

  bool operator==(const DdsConfig&) const = default;
};

/// Which part a process plays on a DDS domain; it decides how the process is discovered.
///
/// Unicast discovery (the loopback and deployment profiles: no multicast) needs the ports
/// of the processes to look for, so the long-running services take a participant index,
/// which fixes their ports (7400 + 250 * domain + 10 + 2 * index). There are only
/// kMaxServiceProcesses of them per host and domain. Clients take none: they listen on
/// ephemeral ports and announce themselves to the services' ports, and the services answer
/// (Cyclone's Internal/UnicastResponseToSPDPMessages, on by default). So any number of
/// clients run on one host; a client discovers only the services, never the other clients,
/// which bounds its discovery cost: its announcement goes to kMaxServiceProcesses ports
/// every second (so it finds a daemon that starts or restarts after it within a second),
/// and each service handles one announcement per client per second.
enum class DdsRole {
  kService,  ///< kaboumd, kaboum-exec: participant index "auto" in 0..kMaxServiceProcesses-1
  kClient,   ///< kaboum and the client library: participant index "none"
};

/// Participant indices of services per host and domain (Cyclone's
/// Discovery/MaxAutoParticipantIndex, for services and clients alike; deploy/dds/*.xml and
/// deploy/security/make-test-pki.sh say the same). A client probes this many ports.
inline constexpr int kMaxServiceProcesses = 16;

/// The Cyclone XML fragment that turns any configuration into a client's: participant index
/// "none", the services' kMaxServiceProcesses ports as the peers' port range, and an
/// announcement every second. Appended
/// (as a second configuration source: "<first>,<fragment>") to a configuration given by
/// $KABOUM_DDS_XML or $CYCLONEDDS_URI (see DefaultDdsConfig).
std::string ClientDiscoveryXml();

/// A Cyclone configuration bound to 127.0.0.1, without multicast, discovering peers by
/// unicast on loopback, with the discovery `tag` (empty: none) so that concurrent tests on
/// one machine cannot see each other, for a process of `role`: services take a participant
/// index in 0..max_services-1, clients none (they find the services on those indices'
/// ports). Throws InvalidArgument if max_services is 0 or above 119, or the tag has
/// characters other than [A-Za-z0-9._-].
std::string LoopbackXml(const std::string& tag = "", DdsRole role = DdsRole::kService,
                        int max_services = kMaxServiceProcesses);

/// The default configuration of a process of `role` (kaboumd and kaboum-exec: kService;
/// kaboum: kClient): domain from $KABOUM_DDS_DOMAIN (default 0); XML from $KABOUM_DDS_XML
/// if set, else Cyclone's own $CYCLONEDDS_URI if set (deployments, deploy/dds/), else
/// LoopbackXml with tag $KABOUM_DDS_TAG. For a client, ClientDiscoveryXml() is appended to
/// the first two. Throws InvalidArgument on a malformed $KABOUM_DDS_DOMAIN.
DdsConfig DefaultDdsConfig(DdsRole role = DdsRole::kService);

}  // namespace kaboum::protocol
