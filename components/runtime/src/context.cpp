#include "magpie/runtime/context.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <ctime>
#include <regex>
#include <stdexcept>

#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/guarded_type.hpp"
#include "magpie/runtime/guid.hpp"
#include "magpie/runtime/qos.hpp"
#include "magpie/runtime/security.hpp"

namespace magpie::runtime {
namespace dds = eprosima::fastdds::dds;

namespace {
std::string PrefixKey(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
  return std::string(reinterpret_cast<const char*>(prefix.value), sizeof(prefix.value));
}
}  // namespace

// Remembers every participant's name by GUID prefix (runs on a DDS thread): the WiFi emulation
// tells which agent wrote a sample from its writer's GUID.
class Context::ParticipantListener final : public dds::DomainParticipantListener {
 public:
  explicit ParticipantListener(Context* owner) : owner_(owner) {}
  void on_participant_discovery(dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) {
      return;  // names are kept after a participant leaves: its last samples may still arrive
    }
    std::lock_guard<std::mutex> lock(owner_->names_mutex_);
    owner_->names_[PrefixKey(info.info.m_guid.guidPrefix)] = info.info.m_participantName.to_string();
  }
#if HAVE_SECURITY
  void onParticipantAuthentication(dds::DomainParticipant*,
                                   eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
    std::lock_guard<std::mutex> lock(owner_->names_mutex_);
    ++owner_->authentication_failures_;
    if (owner_->unauthenticated_.size() < 1024) owner_->unauthenticated_.insert(PrefixKey(info.guid.guidPrefix));
  }
#endif

 private:
  Context* owner_;
};

Context::Context(const ContextOptions& options, Executor& executor)
    : options_(options),
      executor_(executor),
      log_(options.agent_id + ".runtime", &executor.clock()),
      start_ns_(executor.clock().NowNs()) {}

std::string Context::ParticipantName(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
  std::lock_guard<std::mutex> lock(names_mutex_);
  auto it = names_.find(PrefixKey(prefix));
  return it == names_.end() ? std::string() : it->second;
}

size_t Context::unauthenticated_participants() const {
  std::lock_guard<std::mutex> lock(names_mutex_);
  return unauthenticated_.size();
}

uint64_t Context::authentication_failures() const {
  std::lock_guard<std::mutex> lock(names_mutex_);
  return authentication_failures_;
}

std::unique_ptr<Context> Context::Create(const ContextOptions& options, Executor& executor,
                                         std::string* error) {
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return nullptr;
  };
  if (!LoadQosProfiles(options.qos_file, error)) return nullptr;
  if (const std::string bad = ValidateLinkEmulation(options.link); !bad.empty()) {
    return fail("link_emulation: " + bad);
  }
  std::unique_ptr<Context> ctx(new Context(options, executor));
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos pqos;
  if (factory->get_participant_qos_from_profile(options.participant_profile, pqos) !=
      ReturnCode_t::RETCODE_OK) {
    return fail(options.qos_file + ": participant profile '" + options.participant_profile +
                "' not found");
  }
  // The participant's name is what DDS spy tools and ROS 2's graph show.
  pqos.name(options.agent_id);
  if (options.security.enabled()) {
    std::string bad;
    if (!CheckEnclave(options.security, static_cast<int64_t>(std::time(nullptr)), &bad)) return fail(bad);
    ApplySecurity(options.security, &pqos);
  }
  ctx->listener_ = std::make_unique<ParticipantListener>(ctx.get());
  ctx->participant_ = factory->create_participant(options.domain_id, pqos, ctx->listener_.get(),
                                                  dds::StatusMask::none());
  if (ctx->participant_ == nullptr) {
    return fail("cannot create a DDS participant on domain " + std::to_string(options.domain_id) +
                (options.security.enabled() ? " with enclave " + options.security.EnclaveDir() +
                                                  " (Fast DDS refused it: see its log above)"
                                            : std::string()));
  }
  // Registry scopes of direct delivery: this context, and its group. With security on too: a
  // publisher hands a sample only to subscriptions whose DDS reader its writer matched, and DDS
  // Security matches only authenticated participants whose permissions allow the topic.
  ctx->own_scope_ = "context " + std::to_string(reinterpret_cast<uintptr_t>(ctx.get()));
  if (!options.intra_group.empty()) {
    ctx->group_scope_ = "group " + std::to_string(options.domain_id) + " " + options.intra_group;
  }
  if (options.intra_process) ctx->RegisterContext(PrefixBytes(ctx->participant_->guid().guidPrefix));
  ctx->publisher_ = ctx->participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  ctx->subscriber_ = ctx->participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (ctx->publisher_ == nullptr || ctx->subscriber_ == nullptr) {
    return fail("cannot create the DDS publisher/subscriber");
  }
  return ctx;
}

Context::~Context() {
  if (participant_ == nullptr) return;
  UnregisterContext();
  // Entities of components are gone by now (Component::Cleanup); delete whatever is left
  // (topics, publisher, subscriber) before the participant.
  for (auto& [name, entry] : topics_) {
    if (entry.refs != 0) {
      log_.Warn() << "topic " << name << " still referenced " << entry.refs << "x at shutdown";
    }
  }
  participant_->delete_contained_entities();
  participant_->set_listener(nullptr);
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

Clock& Context::clock() { return executor_.clock(); }

std::string Context::AgentTopic(const std::string& name) const {
  return "rt/" + options_.agent_id + "/" + name;
}

std::string Context::SwarmTopic(const std::string& name) { return "rt/swarm/" + name; }

bool Context::IsValidTopicName(const std::string& name) {
  static const std::regex pattern("rt(/[A-Za-z0-9_]+)+");
  return std::regex_match(name, pattern);
}

dds::Topic* Context::AcquireTopic(const std::string& topic_name, dds::TopicDataType* type) {
  std::unique_ptr<dds::TopicDataType> owned(type);
  if (!IsValidTopicName(topic_name)) {
    throw std::runtime_error("invalid topic name '" + topic_name +
                             "': expected rt/<token>/... with tokens of [A-Za-z0-9_]");
  }
  const std::string type_name = owned->getName();
  auto it = topics_.find(topic_name);
  if (it != topics_.end()) {
    if (it->second.topic->get_type_name() != type_name) {
      throw std::runtime_error("topic " + topic_name + " already has type " +
                               it->second.topic->get_type_name() + ", not " + type_name);
    }
    ++it->second.refs;
    return it->second.topic;
  }
  if (participant_->find_type(type_name).empty()) {
    // Every sample from the wire passes its type's check before our generated code sees it.
    owned = std::make_unique<GuardedType>(std::move(owned));
    // Never announce type objects (Fast DDS issue 3296 crashes peers that receive one of a type
    // with a sequence of structs); the generated code has none either (cmake/MagpieIdl.cmake).
    owned->auto_fill_type_object(false);
    owned->auto_fill_type_information(false);
    dds::TypeSupport support(owned.release());
    if (support.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot register type " + type_name);
    }
  }
  dds::Topic* topic = participant_->create_topic(topic_name, type_name, dds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw std::runtime_error("cannot create topic " + topic_name);
  topics_[topic_name] = {topic, 1};
  return topic;
}

void Context::ReleaseTopic(dds::Topic* topic) {
  for (auto it = topics_.begin(); it != topics_.end(); ++it) {
    if (it->second.topic != topic) continue;
    if (--it->second.refs == 0) {
      participant_->delete_topic(topic);
      topics_.erase(it);
    }
    return;
  }
}

void Context::CountRejected(const std::string& topic, uint64_t count, const std::string& reason) {
  Rejections& r = rejected_[topic];
  const uint64_t before = r.malformed;
  r.malformed += count;
  r.last_reason = reason;
  uint64_t mark = 1;
  while (mark <= before) mark *= 10;  // the first rejection, then 10, 100, 1000, ...
  if (r.malformed >= mark) {
    log_.Warn() << "rejected " << r.malformed << " sample" << (r.malformed == 1 ? "" : "s") << " on " << topic
                << " (last: " << reason << ")";
  }
}

bool Context::SentBy(const MessageInfo& info, const std::string& enclave, const std::string& topic) {
  if (!options_.security.enabled()) return true;
  auto it = enclave_prefixes_.find(enclave);
  if (it == enclave_prefixes_.end()) {
    if (enclave_prefixes_.size() >= 256) enclave_prefixes_.clear();  // names a peer made up
    it = enclave_prefixes_.emplace(enclave, AuthenticatedPrefix(enclave)).first;
  }
  const std::array<uint8_t, 6>& expected = it->second;
  if (std::equal(expected.begin(), expected.end(), info.writer_prefix.begin())) return true;
  CountRejected(topic, 1, "a sample for " + enclave + " written by another enclave");
  return false;
}

namespace {
// Every context's subscriptions open to direct delivery, by "<scope>|<topic>".
struct IntraRegistry {
  std::mutex mutex;
  std::map<std::string, std::vector<SubscriptionBase*>> subscriptions;
  std::map<std::string, std::vector<PublicationTap*>> taps;  // by scope
  struct Entry {
    std::string own_scope, group_scope, agent_id;
  };
  std::map<std::array<uint8_t, 12>, Entry> contexts;  // with intra_process on, by GUID prefix
  std::atomic<uint64_t> version{0};
  std::atomic<uint64_t> tickets{0};
};
IntraRegistry& Registry() {
  static IntraRegistry r;
  return r;
}
}  // namespace

std::mutex& Context::intra_mutex() { return Registry().mutex; }
uint64_t Context::intra_version() { return Registry().version.load(); }
uint64_t Context::NextTicket() { return Registry().tickets.fetch_add(1) + 1; }

void Context::IntraSubscriptions(const std::string& topic, std::vector<SubscriptionBase*>* out) const {
  const auto& subs = Registry().subscriptions;
  for (const std::string* scope : {&own_scope_, &group_scope_}) {
    if (scope->empty()) continue;
    auto it = subs.find(*scope + "|" + topic);
    if (it != subs.end()) out->insert(out->end(), it->second.begin(), it->second.end());
  }
}

void Context::RegisterIntra(const std::string& topic, SubscriptionBase* s, bool groupable) {
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const std::string& scope = groupable && !group_scope_.empty() ? group_scope_ : own_scope_;
  r.subscriptions[scope + "|" + topic].push_back(s);
  r.version.fetch_add(1);
}

void Context::UnregisterIntra(const std::string& topic, SubscriptionBase* s) {
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const std::string* scope : {&own_scope_, &group_scope_}) {
    if (scope->empty()) continue;
    auto it = r.subscriptions.find(*scope + "|" + topic);
    if (it == r.subscriptions.end()) continue;
    it->second.erase(std::remove(it->second.begin(), it->second.end(), s), it->second.end());
    if (it->second.empty()) r.subscriptions.erase(it);
  }
  r.version.fetch_add(1);
}

void Context::RegisterContext(const std::array<uint8_t, 12>& prefix) {
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.contexts[prefix] = IntraRegistry::Entry{own_scope_, group_scope_, options_.agent_id};
  registered_prefix_ = prefix;
}

void Context::UnregisterContext() {
  if (!registered_prefix_) return;
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.contexts.erase(*registered_prefix_);
  registered_prefix_.reset();
}

void Context::AddTap(PublicationTap* tap, bool groupable) {
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.taps[groupable && !group_scope_.empty() ? group_scope_ : own_scope_].push_back(tap);
  r.version.fetch_add(1);
}

void Context::RemoveTap(PublicationTap* tap) {
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const std::string* scope : {&own_scope_, &group_scope_}) {
    auto it = r.taps.find(*scope);
    if (scope->empty() || it == r.taps.end()) continue;
    it->second.erase(std::remove(it->second.begin(), it->second.end(), tap), it->second.end());
    if (it->second.empty()) r.taps.erase(it);
  }
  r.version.fetch_add(1);
}

void Context::IntraTaps(std::vector<PublicationTap*>* out) const {
  const auto& taps = Registry().taps;
  for (const std::string* scope : {&own_scope_, &group_scope_}) {
    if (scope->empty()) continue;
    auto it = taps.find(*scope);
    if (it != taps.end()) out->insert(out->end(), it->second.begin(), it->second.end());
  }
}

bool Context::TapReaches(const std::array<uint8_t, 12>& prefix, bool groupable,
                         std::string* writer_agent) const {
  IntraRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto it = r.contexts.find(prefix);
  if (it == r.contexts.end()) return false;
  const bool reaches = it->second.own_scope == own_scope_ ||
                       (groupable && !group_scope_.empty() && it->second.group_scope == group_scope_);
  if (reaches && writer_agent != nullptr) *writer_agent = it->second.agent_id;
  return reaches;
}

uint64_t Context::rejected_total() const {
  uint64_t n = 0;
  for (const auto& [topic, r] : rejected_) n += r.malformed;
  return n;
}

}  // namespace magpie::runtime
