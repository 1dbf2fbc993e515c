#pragma once
/// @file
/// Thin typed wrappers over the Cyclone DDS C API: a Participant owning the domain, typed
/// Writer<M> / Reader<M> for every message of messages.h (topic and QoS from topics.h), and a
/// WaitSet to block on several readers with a wake-up for shutdown.
///
/// Thread safety: Cyclone entities are thread safe; a Writer or Reader may be used from
/// several threads. Objects must not outlive their Participant.
/// Errors: DDS failures throw kaboum::IoError naming the call, Cyclone's return code and
/// the errors Cyclone logged during the call; a failure that is a resource running out
/// (participant index, file descriptors, threads) throws DdsResourceError instead.

#include <dds/dds.h>

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/protocol/topics.h"

namespace kaboum::protocol {

/// Which DDS resource ran out, its limit and the setting that raises it.
struct DdsShortage {
  std::string resource;  ///< e.g. "DDS participant index", "file descriptors"
  std::string limit;     ///< the limit that was hit, with its value
  std::string setting;   ///< what raises it
};

/// A DDS resource ran out. what(): "DDS: out of <resource>: <limit>; raise it with
/// <setting> (<call> failed: <Cyclone's messages>)".
class DdsResourceError : public ResourceExhausted {
 public:
  DdsResourceError(DdsShortage shortage, const std::string& detail);
  const DdsShortage& shortage() const { return shortage_; }

 private:
  DdsShortage shortage_;
};

/// The shortage behind a failed DDS call, from its return code and the error messages
/// Cyclone logged during it (without their headers); nullopt if it is not one. `xml` is
/// the process's configuration (for the configured participant index range). Pure.
std::optional<DdsShortage> DiagnoseDdsFailure(int return_code,
                                              const std::vector<std::string>& messages,
                                              const std::string& xml);

/// File descriptors a process needs free to create a DDS domain on one interface: three
/// sockets (unicast discovery and data, transmit) and a wake-up pipe. Cyclone crashes
/// instead of failing when it cannot open them, so Participant checks first.
inline constexpr int kDdsDomainFileDescriptors = 5;

/// "<name>#<16 random hex digits>" (std::random_device): the `source` key of a process's
/// status samples (messages.h), distinct for every process, so two processes configured
/// with the same name never write the same DDS instance. Call once per process and keep it.
std::string ProcessSource(const std::string& name);

/// What a participant is to its peers. Every reader and writer of a participant with a
/// role carries it in its DDS USER_DATA ("kaboum-role=daemon"), so a peer tells the
/// daemon's endpoints from the other endpoints of a topic (a live view's or a test's
/// reader of kaboum/plan_request) by what they are, not by how many matched.
enum class PeerRole {
  kUnnamed,  ///< no role in USER_DATA (clients, executors, views, tests)
  kDaemon,   ///< kaboumd
};

/// The GUID of a remote participant (DDS participant key).
using ParticipantKey = std::array<unsigned char, 16>;

/// One DDS domain participant. Creates the Cyclone domain from config.xml if the process
/// has not done so yet (several Participants of one process share it).
class Participant {
 public:
  /// Throws IoError if the domain or participant cannot be created (bad XML, ports taken),
  /// DdsResourceError if that is because a resource ran out (no free participant index,
  /// fewer than kDdsDomainFileDescriptors free file descriptors, no thread).
  explicit Participant(const DdsConfig& config, PeerRole role = PeerRole::kUnnamed);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  dds_entity_t handle() const { return participant_; }
  std::uint32_t domain_id() const { return domain_id_; }
  PeerRole role() const { return role_; }

  /// The topic `name` of type `descriptor` (created once per participant).
  dds_entity_t Topic(const dds_topic_descriptor_t* descriptor, const char* name);

 private:
  std::uint32_t domain_id_;
  PeerRole role_;
  bool owns_domain_ = false;  // holds a reference in the process-wide domain registry
  dds_entity_t participant_ = 0;
  std::mutex mutex_;
  std::map<std::string, dds_entity_t> topics_;
};

namespace internal {
/// Per-message codec, specialised in protocol/src (topic, QoS, descriptor, conversions).
template <typename M>
struct Codec;
dds_qos_t* MakeQos(QosProfile profile);
}  // namespace internal

/// Typed writer of message M on its topic with its profile's QoS.
template <typename M>
class Writer {
 public:
  explicit Writer(Participant& participant);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Publishes one sample. Throws IoError on a DDS failure. Note: a sample written before
  /// any reader matched is lost for kCommand topics; call WaitForReaders first.
  void Write(const M& message);
  /// Unregisters the instance with message's keys (removes it from durable history).
  void Dispose(const M& message);
  /// Blocks until at least `count` readers matched or `timeout` passed; returns whether
  /// they did.
  bool WaitForReaders(std::size_t count, std::chrono::milliseconds timeout);
  /// Readers currently matched.
  std::size_t matched_readers() const;
  /// The participants of `role` that have a reader matched with this writer.
  std::set<ParticipantKey> MatchedReaderParticipants(PeerRole role) const;
  dds_entity_t handle() const { return writer_; }

 private:
  dds_entity_t writer_ = 0;
};

/// Typed reader of message M on its topic with its profile's QoS.
template <typename M>
class Reader {
 public:
  /// keep_last > 0 replaces the profile's reader history by KEEP_LAST keep_last per
  /// instance: a reader of a last-value topic (kState, kStateLive) that must see every
  /// value an instance took, not only the latest when it takes (history is not matched
  /// against the writers', and late joiners still get the writers' durable last values).
  explicit Reader(Participant& participant, std::uint32_t keep_last = 0);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Removes and returns up to max_samples available samples (oldest first).
  std::vector<M> Take(std::size_t max_samples = 64);
  /// Blocks until a sample is available or `timeout` passed; returns whether one is.
  bool WaitForData(std::chrono::milliseconds timeout);
  /// Blocks until at least `count` writers matched or `timeout` passed.
  bool WaitForWriters(std::size_t count, std::chrono::milliseconds timeout);
  /// Writers currently matched / currently alive (liveliness).
  std::size_t matched_writers() const;
  std::size_t alive_writers() const;
  /// The participants of `role` that have a writer matched with this reader.
  std::set<ParticipantKey> MatchedWriterParticipants(PeerRole role) const;
  /// Read condition that triggers while samples are available (for WaitSet).
  dds_entity_t condition() const { return condition_; }
  dds_entity_t handle() const { return reader_; }

 private:
  dds_entity_t reader_ = 0;
  dds_entity_t condition_ = 0;
  dds_entity_t waitset_ = 0;
};

/// Blocks until `ready()` holds or `timeout` passed, checking it again whenever one of
/// `writers` (Writer::handle) matches or loses a reader, one of `readers` (Reader::handle)
/// a writer, and at least every 50 ms; returns ready(). The endpoints belong to one
/// participant.
bool WaitForMatches(const std::vector<dds_entity_t>& writers,
                    const std::vector<dds_entity_t>& readers, std::chrono::milliseconds timeout,
                    const std::function<bool()>& ready);

/// Blocks on the read conditions of several readers; Wake() interrupts a wait from any
/// thread (for shutdown).
class WaitSet {
 public:
  explicit WaitSet(Participant& participant);
  ~WaitSet();
  WaitSet(const WaitSet&) = delete;
  WaitSet& operator=(const WaitSet&) = delete;

  template <typename M>
  void Attach(const Reader<M>& reader) {
    AttachCondition(reader.condition());
  }
  void AttachCondition(dds_entity_t condition);
  /// Waits until a condition triggers, Wake() was called, or timeout; returns true unless
  /// it timed out. Clears a pending Wake().
  bool Wait(std::chrono::milliseconds timeout);
  void Wake();

 private:
  dds_entity_t waitset_ = 0;
  dds_entity_t guard_ = 0;
};

}  // namespace kaboum::protocol
