// DDS Security from a team keystore: the keystore script's enclaves pass the checks, each kind of
// bad enclave is named with its file, and an intruder without a certificate or with another
// agent's certificate reads nothing and publishes nothing it may not (each on its own domain).
#include "magpie/runtime/security.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "magpie/runtime/container.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/attitude_thrust_command.hpp"
#include "sensor_msgs/msg/image.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {

namespace fs = std::filesystem;

std::string MakeKeystore(const std::string& dir, const std::string& extra = "") {
  const std::string cmd = "bash '" + testing::SourceDir() + "/bringup/security/make_keystore.sh' '" + dir +
                          "' --agents mav1,mav2 --force " + extra + " > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return dir;
}

int64_t Now() { return static_cast<int64_t>(std::time(nullptr)); }

std::string Check(const std::string& ks, const std::string& enclave, int64_t now = Now()) {
  std::string error;
  return CheckEnclave({ks, enclave}, now, &error) ? std::string() : error;
}

class KeystoreTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    MakeKeystore(dir_->path() + "/ks");
    MakeKeystore(dir_->path() + "/other");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Ks() { return dir_->path() + "/ks"; }
  static std::string Other() { return dir_->path() + "/other"; }
  // A copy of the keystore to break.
  std::string Copy() {
    const std::string to = dir_->path() + "/broken_" + std::to_string(++copies_);
    fs::copy(Ks(), to, fs::copy_options::recursive);
    return to;
  }
  static testing::TempDir* dir_;
  int copies_ = 0;
};
testing::TempDir* KeystoreTest::dir_ = nullptr;

TEST_F(KeystoreTest, EveryEnclaveOfTheScriptPassesTheChecks) {
  for (const char* e : {"mav1", "mav2", "ground", "base", "tools", "sim"}) EXPECT_EQ(Check(Ks(), e), "") << e;
  EXPECT_TRUE(fs::exists(Ks() + "/public/identity_ca.cert.pem"));
  EXPECT_TRUE(fs::exists(Ks() + "/private/permissions_ca.key.pem"));
  EXPECT_TRUE(fs::exists(Ks() + "/enclaves/governance.p7s"));
}

TEST_F(KeystoreTest, EachBadEnclaveIsNamedWithItsFileAndWhatIsWrong) {
  const std::string mav1 = "/enclaves/mav1";
  EXPECT_NE(Check(Ks(), "mav9").find("no such enclave in keystore"), std::string::npos);
  {
    const std::string k = Copy();
    fs::remove(k + mav1 + "/permissions.p7s");
    EXPECT_EQ(Check(k, "mav1"), k + mav1 + "/permissions.p7s: missing or unreadable");
  }
  {  // an identity of another keystore
    const std::string k = Copy();
    fs::copy_file(Other() + mav1 + "/cert.pem", k + mav1 + "/cert.pem", fs::copy_options::overwrite_existing);
    fs::copy_file(Other() + mav1 + "/key.pem", k + mav1 + "/key.pem", fs::copy_options::overwrite_existing);
    EXPECT_EQ(Check(k, "mav1"), k + mav1 + "/cert.pem: not signed by " + k + mav1 +
                                    "/identity_ca.cert.pem (a certificate of another keystore?)");
  }
  {  // a key that is not the certificate's
    const std::string k = Copy();
    fs::copy_file(k + "/enclaves/mav2/key.pem", k + mav1 + "/key.pem", fs::copy_options::overwrite_existing);
    EXPECT_EQ(Check(k, "mav1"), k + mav1 + "/key.pem: is not the key of " + k + mav1 + "/cert.pem");
  }
  {  // another enclave's identity
    const std::string k = Copy();
    for (const char* f : {"cert.pem", "key.pem"}) {
      fs::copy_file(k + "/enclaves/mav2/" + f, k + mav1 + "/" + f, fs::copy_options::overwrite_existing);
    }
    EXPECT_EQ(Check(k, "mav1"), k + mav1 + "/cert.pem: subject CN=mav2, expected CN=mav1 (the certificate of another enclave?)");
  }
  {  // another enclave's permissions
    const std::string k = Copy();
    fs::copy_file(k + "/enclaves/mav2/permissions.p7s", k + mav1 + "/permissions.p7s",
                  fs::copy_options::overwrite_existing);
    EXPECT_EQ(Check(k, "mav1"), k + mav1 + "/permissions.p7s: grants nothing to CN=mav1 (the permissions of another enclave?)");
  }
  {  // permissions signed by another keystore's CA
    const std::string k = Copy();
    fs::copy_file(Other() + mav1 + "/permissions.p7s", k + mav1 + "/permissions.p7s",
                  fs::copy_options::overwrite_existing);
    EXPECT_NE(Check(k, "mav1").find(k + mav1 + "/permissions.p7s: not signed by " + k + mav1 + "/permissions_ca.cert.pem"),
              std::string::npos);
  }
  // Expired: the same keystore 400 days from now (made for 365).
  EXPECT_NE(Check(Ks(), "mav1", Now() + 400 * 86400).find(Ks() + mav1 + "/cert.pem: expired on "), std::string::npos);
}

TEST(Keystore, ShippedPermissionsMatchTheTopicTable) {
  // The rules the script writes, regenerated, against the reference copy in bringup/security
  // (no drift between the topic table, the script and what is documented).
  const std::string src = testing::SourceDir() + "/bringup/security";
  for (const char* role : {"agent", "ground", "base", "tools", "sim"}) {
    const std::string name = std::string(role) == "agent" ? "mav1" : role;
    const std::string out = testing::BinaryDir() + "/tmp_permissions_" + role + ".xml";
    const std::string cmd = "bash '" + src + "/make_keystore.sh' /nonexistent --permissions-only " + name + " " + role +
                            " > '" + out + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string diff = "diff -u '" + src + "/permissions/" + role + ".xml' '" + out + "'";
    EXPECT_EQ(std::system(diff.c_str()), 0) << diff;
  }
}

TEST(Keystore, ContainerConfigReadsSecurityWithFileLineKey) {
  testing::TempDir dir;
  std::string error;
  ContainerConfig config;
  const std::string ok = dir.Write("ok.yaml", "agent_id: mav1\nqos_profiles: x.xml\nsecurity:\n  keystore: ks\n");
  ASSERT_TRUE(LoadContainerConfig(ok, &config, &error)) << error;
  EXPECT_EQ(config.security.keystore, dir.path() + "/ks") << "relative to the file";
  EXPECT_EQ(config.security.enclave, "") << "the container's agent_id when it starts";
  const std::string no_ks = dir.Write("no_ks.yaml", "agent_id: mav1\nqos_profiles: x.xml\nsecurity:\n  enclave: mav1\n");
  EXPECT_FALSE(LoadContainerConfig(no_ks, &config, &error));
  EXPECT_NE(error.find(no_ks + ":4: security.keystore: expected the keystore directory"), std::string::npos) << error;
  const std::string unknown = dir.Write("unknown.yaml", "agent_id: mav1\nqos_profiles: x.xml\nsecurity:\n  keystore: ks\n  cert: x\n");
  EXPECT_FALSE(LoadContainerConfig(unknown, &config, &error));
  EXPECT_NE(error.find("security.cert: unknown key; expected one of keystore, enclave"), std::string::npos) << error;
}

TEST_F(KeystoreTest, AContainerWithABadEnclaveFailsWithTheFileNotAFastDdsError) {
  SimClock clock;
  Executor executor{clock};
  std::string error;
  ContextOptions o{"mav1", testing::UniqueDomain(12), testing::QosFile()};
  o.security = {Ks(), "mav7"};
  EXPECT_EQ(Context::Create(o, executor, &error), nullptr);
  EXPECT_NE(error.find(Ks() + "/enclaves/mav7: no such enclave in keystore"), std::string::npos) << error;
}

// Two secure agents and an intruder on a domain of their own, every participant in this process
// (UDP/SHM: Fast DDS does no intra-process delivery for secured participants).
class Intruder : public KeystoreTest {
 protected:
  void SetUp() override {
    domain_ = testing::UniqueDomain(11);
    std::string error;
    ContextOptions o1{"mav1", domain_, testing::QosFile(), "magpie_participant"};
    o1.security = {Ks(), "mav1"};
    mav1_ = Context::Create(o1, executor_, &error);
    ASSERT_TRUE(mav1_) << error;
    ContextOptions os{"sim", domain_, testing::QosFile(), "magpie_participant"};
    os.security = {Ks(), "sim"};
    sim_ = Context::Create(os, executor_, &error);
    ASSERT_TRUE(sim_) << error;
    commands_ = std::make_unique<Subscription<magpie_msgs::msg::AttitudeThrustCommand>>(
        *mav1_, "rt/mav1/attitude_thrust_command", "command", nullptr,
        [this](const magpie_msgs::msg::AttitudeThrustCommand&, const MessageInfo&) { ++commands_received_; });
    states_ = std::make_unique<Subscription<magpie_msgs::msg::AgentState>>(
        *mav1_, "rt/swarm/agent_state", "state", nullptr,
        [this](const magpie_msgs::msg::AgentState& s, const MessageInfo& info) {
          // The key-level check the mission and position control make.
          if (mav1_->SentBy(info, s.agent_id(), "rt/swarm/agent_state")) state_ids_.push_back(s.agent_id());
        });
    images_ = std::make_unique<Publisher<sensor_msgs::msg::Image>>(*sim_, "rt/mav1/camera/image_raw", "sensor", nullptr);
  }
  // Spins for `seconds` of wall time while `each` runs every 50 ms.
  template <class F>
  void For(double seconds, F each) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      each();
      executor_.SpinSome();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  void PublishImage() {
    sensor_msgs::msg::Image m;
    m.width(4);
    m.height(2);
    m.step(4);
    m.encoding("mono8");
    m.data().assign(8, 1);
    images_->Publish(m);
  }
  int domain_ = 0;
  SimClock clock_;
  Executor executor_{clock_};
  std::unique_ptr<Context> mav1_, sim_;
  std::unique_ptr<Subscription<magpie_msgs::msg::AttitudeThrustCommand>> commands_;
  std::unique_ptr<Subscription<magpie_msgs::msg::AgentState>> states_;
  std::unique_ptr<Publisher<sensor_msgs::msg::Image>> images_;
  int commands_received_ = 0;
  std::vector<std::string> state_ids_;
};

TEST_F(Intruder, WithoutACertificateReadsNothingAndIsHeardByNobody) {
  std::string error;
  auto intruder = Context::Create({"intruder", domain_, testing::QosFile(), "magpie_participant"}, executor_, &error);
  ASSERT_TRUE(intruder) << error;
  int images = 0;
  Subscription<sensor_msgs::msg::Image> camera(*intruder, "rt/mav1/camera/image_raw", "sensor", nullptr,
                                               [&](const sensor_msgs::msg::Image&, const MessageInfo&) { ++images; });
  Publisher<magpie_msgs::msg::AttitudeThrustCommand> attitude(*intruder, "rt/mav1/attitude_thrust_command", "command", nullptr);
  Publisher<magpie_msgs::msg::AgentState> state(*intruder, "rt/swarm/agent_state", "state", nullptr);
  For(4.0, [&] {
    PublishImage();
    attitude.Publish(magpie_msgs::msg::AttitudeThrustCommand());
    magpie_msgs::msg::AgentState s;
    s.agent_id("mav1");
    state.Publish(s);
  });
  EXPECT_EQ(images, 0);
  EXPECT_EQ(camera.matched_writers(), 0);
  EXPECT_EQ(commands_received_, 0);
  EXPECT_EQ(commands_->matched_writers(), 0);
  EXPECT_TRUE(state_ids_.empty());
}

TEST_F(Intruder, WithAnotherAgentsCertificateMayNotTouchThatAgentsTopics) {
  std::string error;
  ContextOptions o{"mav2", domain_, testing::QosFile(), "magpie_participant"};
  o.security = {Ks(), "mav2"};
  auto mav2 = Context::Create(o, executor_, &error);
  ASSERT_TRUE(mav2) << error;
  // Its permissions name rt/mav2/*, rt/swarm/agent_state and reads of rt/mav2/*, rt/swarm/*:
  // Fast DDS refuses the endpoints outright.
  EXPECT_THROW(Publisher<magpie_msgs::msg::AttitudeThrustCommand>(*mav2, "rt/mav1/attitude_thrust_command", "command", nullptr),
               std::runtime_error);
  EXPECT_THROW(Subscription<sensor_msgs::msg::Image>(*mav2, "rt/mav1/camera/image_raw", "sensor", nullptr,
                                                     [](const sensor_msgs::msg::Image&, const MessageInfo&) {}),
               std::runtime_error);
  // What it may do, it can: its own team-topic samples reach mav1. A sample that says it is
  // mav1's is dropped and counted by the key-level check.
  Publisher<magpie_msgs::msg::AgentState> state(*mav2, "rt/swarm/agent_state", "state", nullptr);
  // The handshake first (it takes longer on a loaded machine): until mav1's reader is matched.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (states_->matched_writers() < 1 && std::chrono::steady_clock::now() < deadline) {
    executor_.SpinSome();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GE(states_->matched_writers(), 1) << "mav2's writer authenticated and matched by mav1 within 60 s";
  For(4.0, [&] {
    magpie_msgs::msg::AgentState s;
    s.agent_id("mav2");
    state.Publish(s);
    s.agent_id("mav1");
    state.Publish(s);
  });
  EXPECT_FALSE(state_ids_.empty()) << "a permitted writer is heard (the negative control)";
  for (const auto& id : state_ids_) EXPECT_EQ(id, "mav2");
  ASSERT_EQ(mav1_->rejected().count("rt/swarm/agent_state"), 1u);
  EXPECT_GT(mav1_->rejected().at("rt/swarm/agent_state").malformed, 0u);
  EXPECT_EQ(mav1_->rejected().at("rt/swarm/agent_state").last_reason, "a sample for mav1 written by another enclave");
  EXPECT_EQ(commands_received_, 0);
}

// The in-process simulation's group with security on: the simulator hands mav1 its camera
// directly (no DDS write, no encryption, so lockstep stays exact), because DDS Security matched
// mav1's reader; a participant of the same group without a certificate is never matched, so the
// direct path never reaches it either.
TEST_F(KeystoreTest, ASecureGroupHandsSamplesOnlyToTheReadersDdsSecurityMatched) {
  const int domain = testing::UniqueDomain(13);
  SimClock clock;
  Executor executor{clock};
  std::string error;
  auto make = [&](const std::string& id, bool secure) {
    ContextOptions o{id, domain, testing::QosFile(), "magpie_participant"};
    o.intra_group = "mission";
    if (secure) o.security = {Ks(), id};
    auto ctx = Context::Create(o, executor, &error);
    EXPECT_TRUE(ctx) << error;
    return ctx;
  };
  auto sim = make("sim", true);
  auto mav1 = make("mav1", true);
  auto intruder = make("intruder", false);
  ASSERT_TRUE(sim && mav1 && intruder);
  Publisher<sensor_msgs::msg::Image> camera(*sim, "rt/mav1/camera/image_raw", "sensor", nullptr);
  int mav1_images = 0, intruder_images = 0;
  Subscription<sensor_msgs::msg::Image> detector(*mav1, "rt/mav1/camera/image_raw", "sensor", nullptr,
                                                 [&](const sensor_msgs::msg::Image&, const MessageInfo& info) {
                                                   ++mav1_images;
                                                   EXPECT_TRUE(mav1->SentBy(info, "sim", "rt/mav1/camera/image_raw"));
                                                 });
  Subscription<sensor_msgs::msg::Image> spy(*intruder, "rt/mav1/camera/image_raw", "sensor", nullptr,
                                            [&](const sensor_msgs::msg::Image&, const MessageInfo&) { ++intruder_images; });
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (camera.matched_readers() < 1 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(camera.matched_readers(), 1) << "the handshake with mav1 completes";
  sensor_msgs::msg::Image m;
  m.width(4);
  m.height(2);
  m.step(4);
  m.encoding("mono8");
  m.data().assign(8, 1);
  for (int i = 0; i < 20; ++i) {
    camera.Publish(m);
    executor.SpinSome();
  }
  EXPECT_EQ(mav1_images, 20) << "every frame, synchronously";
  EXPECT_EQ(detector.intra_received(), 20u);
  EXPECT_EQ(camera.intra_delivered(), 20u);
  EXPECT_EQ(camera.dds_skipped(), 20u) << "nobody else is matched: nothing on the wire";
  EXPECT_EQ(intruder_images, 0);
  EXPECT_EQ(spy.intra_received(), 0u);
  EXPECT_EQ(spy.matched_writers(), 0);
}

TEST_F(Intruder, TheGuidOfASecuredParticipantComesFromItsCertificate) {
  const auto expected = AuthenticatedPrefix("mav1");
  const auto& actual = mav1_->participant()->guid().guidPrefix.value;
  for (int i = 0; i < 6; ++i) EXPECT_EQ(actual[i], expected[i]) << i;
  EXPECT_NE(AuthenticatedPrefix("mav2"), expected);
}

}  // namespace
}  // namespace magpie::runtime
