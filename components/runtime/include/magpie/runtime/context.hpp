// One DomainParticipant and what hangs off it: registered types, topics (owned by the
// participant, looked up before created, so two components may use one topic), the DDS publisher
// and subscriber, the executor and clock the participant's callbacks run on.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "magpie/runtime/log.hpp"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace magpie::runtime {

class Executor;
class Clock;

struct ContextOptions {
  std::string agent_id;                   // "mav1": the namespace of per-agent topics
  int domain_id = 0;                      // DDS domain, [0, 232]
  std::string qos_file;                   // QoS XML (profiles "sensor" "state" "command" "latched")
  std::string participant_profile = "magpie_participant";  // participant profile in qos_file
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

 private:
  Context(const ContextOptions& options, Executor& executor);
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
};

}  // namespace magpie::runtime
