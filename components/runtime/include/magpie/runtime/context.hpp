// One DomainParticipant and what hangs off it: registered types, topics (owned by the
// participant, looked up before created, so two components may use one topic), the DDS publisher
// and subscriber, the executor and clock the participant's callbacks run on.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/link_emulation.hpp"
#include "magpie/runtime/log.hpp"
#include "magpie/runtime/security.hpp"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class TopicDataType;
}  // namespace eprosima::fastdds::dds
namespace eprosima::fastrtps::rtps {
struct GuidPrefix_t;
}  // namespace eprosima::fastrtps::rtps

namespace magpie::runtime {

class Executor;
class Clock;

struct ContextOptions {
  std::string agent_id;                   // "mav1": the namespace of per-agent topics
  int domain_id = 0;                      // DDS domain, [0, 232]
  std::string qos_file;                   // QoS XML (profiles "sensor" "state" "command" "latched")
  std::string participant_profile = "magpie_participant";  // participant profile in qos_file
  // WiFi emulation on the samples this participant's readers take from other agents (off by
  // default; link_emulation.hpp).
  LinkEmulationOptions link{};
  // DDS Security from a team keystore (security.hpp); off when security.keystore is empty.
  SecurityOptions security{};
  // Samples between publishers and subscriptions of this context are handed over directly,
  // without serialisation (entities.hpp); DDS carries them only to readers elsewhere.
  bool intra_process = true;
  // Contexts of one process with the same non-empty group (and domain) share that direct path as
  // one container would, on topics outside the WiFi emulation, to the readers DDS matched (so
  // with security on, only those its permissions allow): the
  // in-process simulation's simulator and agents (a simulated sensor reaches the stack as its
  // driver in the agent's container would hand it over). Empty: this context only.
  std::string intra_group{};
};

class Context {
 public:
  // Returns nullptr with `error` set when the QoS file or the participant cannot be created.
  static std::unique_ptr<Context> Create(const ContextOptions& options, Executor& executor,
                                         std::string* error);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const std::string& agent_id() const { return options_.agent_id; }
  const ContextOptions& options() const { return options_; }
  Executor& executor() { return executor_; }
  Clock& clock();
  const Logger& log() const { return log_; }

  // "rt/<agent>/<name>" (per-agent) and "rt/swarm/<name>" (shared), as ROS 2's rmw names them.
  std::string AgentTopic(const std::string& name) const;
  static std::string SwarmTopic(const std::string& name);
  // Validates a topic name: "rt/" followed by one or more [A-Za-z0-9_] tokens separated by '/'.
  static bool IsValidTopicName(const std::string& name);

  eprosima::fastdds::dds::DomainParticipant* participant() { return participant_; }
  eprosima::fastdds::dds::Publisher* dds_publisher() { return publisher_; }
  eprosima::fastdds::dds::Subscriber* dds_subscriber() { return subscriber_; }

  // Registers the type (taking ownership of `type`, or deleting it if a type of that name is
  // already registered) and finds or creates the topic. Reference-counted: every Acquire needs a
  // Release. Throws std::runtime_error naming the topic on failure (e.g. a topic of that name
  // with another type).
  eprosima::fastdds::dds::Topic* AcquireTopic(const std::string& topic_name,
                                              eprosima::fastdds::dds::TopicDataType* type);
  void ReleaseTopic(eprosima::fastdds::dds::Topic* topic);

  // The name (agent id) of a discovered participant, "" if not (yet) discovered. Thread-safe.
  std::string ParticipantName(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const;
  // The clock when the context was created: WiFi-emulation outages count from there.
  int64_t start_ns() const { return start_ns_; }
  // WiFi emulation counters summed over this participant's readers (executor thread).
  const LinkStats& link_stats() const { return link_stats_; }
  void AddLinkStats(const LinkStats& delta) { link_stats_ += delta; }
  // Samples this participant's readers rejected, per topic (executor thread). The first
  // rejection on a topic and every tenfold count after it are logged as warnings.
  void CountRejected(const std::string& topic, uint64_t count, const std::string& reason);
  const std::map<std::string, Rejections>& rejected() const { return rejected_; }
  // The key-level check of keyed team topics: with security on, whether the sample described by
  // `info` was written by the participant authenticated as `enclave` (security.hpp,
  // AuthenticatedPrefix); a sample that says it is another agent's is counted as rejected on
  // `topic`. Always true with security off (nothing to check against).
  bool SentBy(const MessageInfo& info, const std::string& enclave, const std::string& topic);
  uint64_t rejected_total() const;
  // With security on: the remote participants DDS Security refused at authentication (no
  // certificate of this team's identity CA, a bad handshake), distinct by GUID prefix (at most
  // 1024 remembered), and how often (Fast DDS retries on each announcement). Thread-safe.
  // Participants without any security, and authenticated ones whose permissions fail, are
  // ignored by Fast DDS without a report: they are simply never matched.
  size_t unauthenticated_participants() const;
  uint64_t authentication_failures() const;

  // Intra-container delivery (entities.hpp), process-wide registry: the subscriptions a
  // publisher of this context may hand samples to directly (its own context's, and its group's),
  // and a version that changes with them. Publishers read it holding intra_mutex().
  static std::mutex& intra_mutex();
  static uint64_t intra_version();
  // Appends the subscriptions of `topic` reachable from this context (holding intra_mutex()).
  void IntraSubscriptions(const std::string& topic, std::vector<SubscriptionBase*>* out) const;
  // `groupable`: reachable from the context's group too (false: its own context only).
  void RegisterIntra(const std::string& topic, SubscriptionBase* s, bool groupable);
  void UnregisterIntra(const std::string& topic, SubscriptionBase* s);
  // Arrival order of samples across subscriptions (both paths), process-wide. Thread-safe.
  static uint64_t NextTicket();
  // Publication taps (entities.hpp): from the next publication on, this context's publishers
  // (and with `groupable`, its group's: ContextOptions::intra_group) hand the samples a tap wants
  // to it. Not while intra_process is off. RemoveTap returns once no publisher is inside Take.
  void AddTap(PublicationTap* tap, bool groupable);
  void RemoveTap(PublicationTap* tap);
  // Appends the taps this context's publishers reach (holding intra_mutex()).
  void IntraTaps(std::vector<PublicationTap*>* out) const;
  // Whether the publishers of the participant with GUID prefix `prefix` (a context of this
  // process with intra_process on) reach a tap this context registers with `groupable`, and the
  // agent id of that context (for PublicationTap::Wants). Thread-safe.
  bool TapReaches(const std::array<uint8_t, 12>& prefix, bool groupable,
                  std::string* writer_agent) const;

 private:
  class ParticipantListener;
  Context(const ContextOptions& options, Executor& executor);
  // This context in the process-wide registry TapReaches looks in (intra_process on only).
  void RegisterContext(const std::array<uint8_t, 12>& prefix);
  void UnregisterContext();
  std::optional<std::array<uint8_t, 12>> registered_prefix_;
  struct TopicEntry {
    eprosima::fastdds::dds::Topic* topic = nullptr;
    int refs = 0;
  };
  ContextOptions options_;
  Executor& executor_;
  Logger log_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, TopicEntry> topics_;
  std::unique_ptr<ParticipantListener> listener_;
  mutable std::mutex names_mutex_;
  std::map<std::string, std::string> names_;  // GUID prefix bytes -> participant name
  std::set<std::string> unauthenticated_;     // GUID prefix bytes (names_mutex_)
  uint64_t authentication_failures_ = 0;      // (names_mutex_)
  int64_t start_ns_ = 0;
  LinkStats link_stats_;
  std::map<std::string, Rejections> rejected_;
  std::string own_scope_, group_scope_;  // registry keys of this context and of its group
  // SentBy's expected GUID prefixes by enclave (a hash per name, not per sample); bounded.
  std::map<std::string, std::array<uint8_t, 6>> enclave_prefixes_;
};

}  // namespace magpie::runtime
