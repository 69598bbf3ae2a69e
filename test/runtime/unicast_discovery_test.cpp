// Unicast discovery (profile magpie_participant_unicast, initial peers 127.0.0.1): Fast DDS sends
// SPDP announcements to an initial peer without a port on the ports of participant ids
// 0 .. maxInitialPeersRange - 1 only (4 by default). Participants 4 and 5 of one host then never
// hear of each other (each announces only to 0..3, and SIMPLE discovery does not relay). The
// shipped transports raise the range to 32. Negative control: with maxInitialPeersRange 4 in
// bringup/qos_profiles.xml this test fails, participants p4 and p5 seeing 4 others each.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/transport/TransportDescriptorInterface.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "magpie/runtime/qos.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {
namespace fdds = eprosima::fastdds::dds;

class Counter final : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(fdds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
    if (info.status != Status::DISCOVERED_PARTICIPANT) return;
    std::lock_guard<std::mutex> lock(mutex_);
    seen_.insert(info.info.m_participantName.to_string());
  }
  size_t seen() {
    std::lock_guard<std::mutex> lock(mutex_);
    return seen_.size();
  }
  bool Saw(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    return seen_.count(name) != 0;
  }

 private:
  std::mutex mutex_;
  std::set<std::string> seen_;
};

struct Team {
  std::vector<std::unique_ptr<Counter>> counters;
  std::vector<fdds::DomainParticipant*> participants;
  ~Team() {
    for (auto* p : participants) {
      p->set_listener(nullptr);
      fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
    }
  }
};

// Six participants on one host with `profile`.
void Start(Team* team, int domain, const std::string& profile) {
  std::string error;
  ASSERT_TRUE(LoadQosProfiles(testing::QosFile(), &error)) << error;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  for (int i = 0; i < 6; ++i) {
    fdds::DomainParticipantQos qos;
    ASSERT_EQ(factory->get_participant_qos_from_profile(profile, qos), ReturnCode_t::RETCODE_OK);
    qos.name("p" + std::to_string(i));
    team->counters.push_back(std::make_unique<Counter>());
    auto* p = factory->create_participant(domain, qos, team->counters.back().get());
    ASSERT_NE(p, nullptr);
    team->participants.push_back(p);
  }
}

bool WaitAllSeeAll(Team* team, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    bool all = true;
    for (auto& c : team->counters) all = all && c->seen() == 5;
    if (all) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

TEST(UnicastDiscovery, SixParticipantsOnOneHostAllFindEachOther) {
  Team team;
  Start(&team, testing::UniqueDomain(5), "magpie_participant_unicast");
  EXPECT_TRUE(WaitAllSeeAll(&team, 20.0));
  for (size_t i = 0; i < team.counters.size(); ++i) EXPECT_EQ(team.counters[i]->seen(), 5u) << i;
}

}  // namespace
}  // namespace magpie::runtime
