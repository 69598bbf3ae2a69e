// A bare DDS participant: registers none of magpie's types, only listens to discovery (as a ROS 2
// tool or a spy that has not seen our IDL would) and reports every writer it discovered. Used by
// test/interop/typeobject_crash_test.sh to show that a running mission cannot crash such a peer.
//   magpie_bare_participant --domain N --seconds S [--min-writers K] [--server IP:PORT]
//                           [--no-typeobject] [--announce-typeobject]
// --server: a super client of the discovery server with id 0 at IP:PORT (told about every
// endpoint, as ros2 CLI tools are); otherwise simple (multicast) discovery.
// --announce-typeobject (the negative control): also writes magpie_msgs/PositionReference from a
// test-only copy generated with -typeobject, announcing its TypeObject (a bounded sequence of
// structs: the shape of Fast DDS issue 3296), as magpie's own writers did before.
// Writers whose discovery data carries a type object or type information are marked TYPEOBJECT.
// Exit 0 when at least K writers were discovered and (--no-typeobject) none announced a type
// object; 1 otherwise; 2 usage.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/utils/IPLocator.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "magpie_msgs/msg/PositionReference.h"
#include "magpie_msgs/msg/PositionReferencePubSubTypes.h"
#include "magpie_msgs/msg/PositionReferenceTypeObject.h"
#include <fastrtps/types/TypeObjectFactory.h>

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

class Listener : public fdds::DomainParticipantListener {
 public:
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status != rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
    // What Fast DDS issue 3296 needs to crash a peer: a type object (or type information
    // pointing at one) in the writer's discovery data.
    const bool typeobject = (info.info.has_type() && info.info.type().m_type_object._d() != 0) ||
                            (info.info.has_type_information() &&
                             info.info.type_information().assigned());
    std::lock_guard<std::mutex> lock(mutex_);
    ++writers_[info.info.topicName().to_string() + "  [" + info.info.typeName().to_string() + "]" +
               (typeobject ? "  TYPEOBJECT" : "")];
    if (typeobject) ++typeobject_writers_;
  }
  int typeobject_writers() {
    std::lock_guard<std::mutex> lock(mutex_);
    return typeobject_writers_;
  }
  std::map<std::string, int> writers() {
    std::lock_guard<std::mutex> lock(mutex_);
    return writers_;
  }

 private:
  std::mutex mutex_;
  std::map<std::string, int> writers_;  // "topic  [type]" -> writers
  int typeobject_writers_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  int domain = -1, min_writers = 1;
  double seconds = 10.0;
  bool announce = false, no_typeobject = false;
  std::string server;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--domain" && i + 1 < argc) {
      domain = std::atoi(argv[++i]);
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (a == "--min-writers" && i + 1 < argc) {
      min_writers = std::atoi(argv[++i]);
    } else if (a == "--server" && i + 1 < argc) {
      server = argv[++i];
    } else if (a == "--no-typeobject") {
      no_typeobject = true;
    } else if (a == "--announce-typeobject") {
      announce = true;
    } else {
      std::fprintf(stderr, "usage: magpie_bare_participant --domain N --seconds S "
                           "[--min-writers K] [--server IP:PORT] [--no-typeobject]\n"
                           "                               [--announce-typeobject]\n");
      return 2;
    }
  }
  if (domain < 0 || domain > 232 || !(seconds > 0.0)) {
    std::fprintf(stderr, "magpie_bare_participant: expected --domain in [0, 232] and --seconds > 0\n");
    return 2;
  }
  Listener listener;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name(announce ? "typeobject_announcer" : "bare_participant");
  if (!server.empty()) {
    const auto colon = server.rfind(':');
    if (colon == std::string::npos) {
      std::fprintf(stderr, "magpie_bare_participant: --server: expected IP:PORT, got '%s'\n",
                   server.c_str());
      return 2;
    }
    rtps::RemoteServerAttributes remote;
    rtps::get_server_client_default_guidPrefix(0, remote.guidPrefix);
    rtps::Locator_t locator;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(locator, server.substr(0, colon));
    locator.port = static_cast<uint32_t>(std::atoi(server.c_str() + colon + 1));
    remote.metatrafficUnicastLocatorList.push_back(locator);
    auto& discovery = qos.wire_protocol().builtin.discovery_config;
    discovery.discoveryProtocol = rtps::DiscoveryProtocol::SUPER_CLIENT;
    discovery.m_DiscoveryServers.push_back(remote);
  }
  fdds::DomainParticipant* participant =
      factory->create_participant(domain, qos, &listener, fdds::StatusMask::none());
  if (participant == nullptr) {
    std::fprintf(stderr, "magpie_bare_participant: cannot create a participant on domain %d\n", domain);
    return 1;
  }
  fdds::DataWriter* writer = nullptr;
  // Constructing a sample of a -typeobject type registers its type objects with Fast DDS's
  // factory; only a type registered there before its writer is created is announced with them
  // (why the hazard depended on construction order). The bare participant must not construct
  // one: it would know the type then.
  std::unique_ptr<magpie_msgs::msg::PositionReference> sample;
  if (announce) {
    sample = std::make_unique<magpie_msgs::msg::PositionReference>();
    sample->trajectory().resize(3);
    // fastddsgen registers type objects under the IDL name (magpie_msgs::msg::PositionReference),
    // the topic's type has the ROS 2 name (-typeros2: magpie_msgs::msg::dds_::PositionReference_):
    // registered under the latter too, the writer announces them as a peer that uses the ROS 2
    // name would (Fast DDS auto-fills the discovery data by the topic's type name).
    auto* types = eprosima::fastrtps::types::TypeObjectFactory::get_instance();
    for (bool complete : {true, false}) {
      types->add_type_object("magpie_msgs::msg::dds_::PositionReference_",
                               magpie_msgs::msg::GetPositionReferenceIdentifier(complete),
                               magpie_msgs::msg::GetPositionReferenceObject(complete));
    }
    fdds::TypeSupport type(new magpie_msgs::msg::PositionReferencePubSubType());
    type->auto_fill_type_object(true);
    type->auto_fill_type_information(true);
    type.register_type(participant);
    fdds::Topic* topic = participant->create_topic("rt/typeobject_test/position_reference", type.get_type_name(),
                                                  fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* pub = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    writer = pub->create_datawriter(topic, fdds::DATAWRITER_QOS_DEFAULT);
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (writer != nullptr) writer->write(sample.get());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  int total = 0;
  for (const auto& [what, count] : listener.writers()) {
    std::printf("%3d  %s\n", count, what.c_str());
    total += count;
  }
  std::printf("magpie_bare_participant: %d writers discovered on %zu topics, %d announcing a type "
              "object\n", total, listener.writers().size(), listener.typeobject_writers());
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  const bool ok = total >= min_writers && !(no_typeobject && listener.typeobject_writers() > 0);
  return ok ? 0 : 1;
}
