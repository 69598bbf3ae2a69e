#include "magpie/recording/recorder_component.hpp"

#include <algorithm>
#include <filesystem>

#include "magpie/runtime/context.hpp"

namespace magpie::recording {
using runtime::CallbackReturn;

CallbackReturn RecorderComponent::OnConfigure() {
  RecorderOptions o;
  o.output = DeclareParameter<std::string>(
      "output_path", "{agent}.mcap",
      {"MCAP file (or the stem of split files <stem>_<n>.mcap), relative to the working "
       "directory; {agent} stands for the agent id", "", {}, {}, {}});
  for (size_t at; (at = o.output.find("{agent}")) != std::string::npos;) {
    o.output.replace(at, 7, agent_id());
  }
  o.topics.include = DeclareParameter<std::vector<std::string>>(
      "topics", {}, {"regexes over full topic names (rt/...); empty: every topic in scope", "", {}, {}, {}});
  o.topics.exclude = DeclareParameter<std::string>("exclude", "", {"regex of topics not to record", "", {}, {}, {}});
  o.topics.all_agents = DeclareParameter<bool>(
      "all_agents", false, {"record every agent's topics, not only this agent's and rt/swarm/...", "", {}, {}, {}});
  o.topics.agent = agent_id();
  o.compression = DeclareParameter<std::string>("compression", "zstd",
                                                {"chunk compression", "", {}, {}, {"zstd", "lz4", "none"}});
  o.queue_bytes = static_cast<uint64_t>(
      DeclareParameter<double>("queue_mb", 256.0, {"hand-off queue bound", "MB", 1.0, 65536.0, {}}) * 1e6);
  o.split_bytes = static_cast<uint64_t>(
      DeclareParameter<double>("split_size_mb", 0.0, {"new file after this many MB (0: never)", "MB", 0.0, 1e9, {}}) * 1e6);
  o.split_duration_s = DeclareParameter<double>(
      "split_duration_s", 0.0, {"new file after this long (0: never)", "s", 0.0, 1e9, {}});
  o.flush_period_s = DeclareParameter<double>(
      "flush_period_s", 1.0, {"a chunk is closed at least this often", "s", 0.01, 3600.0, {}});
  const std::string log_time = DeclareParameter<std::string>(
      "log_time", "clock",
      {"the samples' log time: clock: this container's clock (simulated time under clock: sim), "
       "system: the system clock", "", {}, {}, {"clock", "system"}});
  if (log_time == "clock") {
    const runtime::Clock* c = &clock();
    o.log_clock = [c] { return static_cast<uint64_t>(std::max<int64_t>(0, c->NowNs())); };
  }
  wait_for_topics_ = DeclareParameter<std::vector<std::string>>(
      "wait_for_topics", {},
      {"topics activation waits for until each is subscribed, so the file holds them from the "
       "start: DDS names (rt/...) or names in the agent's namespace (imu: rt/<agent>/imu)", "",
       {}, {}, {}});
  for (std::string& t : wait_for_topics_) {
    if (t.compare(0, 3, "rt/") != 0) t = AgentTopic(t);
  }
  wait_for_topics_s_ = DeclareParameter<double>(
      "wait_for_topics_s", 10.0, {"how long activation waits for wait_for_topics", "s", 0.0, 600.0, {}});
  if (DeclareParameter<bool>(
          "tap_container", true,
          {"take the samples this container's publishers publish (and, in an in-process "
           "simulation, the simulator's of this agent) directly, without DDS and without a copy "
           "(docs/recording.md); false: every topic through a DDS reader", "", {}, {}, {}})) {
    o.tap_context = &context();
    o.tap_group = true;
  }
  o.domain_id = context().options().domain_id;
  o.qos_file = context().options().qos_file;
  o.participant_profile = context().options().participant_profile;
  // The container's enclave: on an agent it may read that agent's and the team's topics (a
  // reader its permissions refuse is not opened).
  o.security = context().options().security;
  std::string error;
  recorder_ = Recorder::Create(o, &error);
  if (!recorder_) {
    log().Error() << error;
    return CallbackReturn::kFailure;
  }
  options_ = o;
  return CallbackReturn::kSuccess;
}

CallbackReturn RecorderComponent::OnActivate() {
  std::string error;
  if (activations_ > 0) {
    // Activated again (e.g. after a pause): a new file next to the first, never over it.
    RecorderOptions o = options_;
    const std::filesystem::path p(options_.output);
    o.output = ((p.parent_path() / p.stem()).string() + "_" + std::to_string(activations_) +
                (p.has_extension() ? p.extension().string() : std::string(".mcap")));
    recorder_ = Recorder::Create(o, &error);
    if (!recorder_) {
      log().Error() << error;
      return CallbackReturn::kFailure;
    }
  }
  ++activations_;
  if (!recorder_->Start(&error)) {
    log().Error() << error;
    return CallbackReturn::kFailure;
  }
  if (!wait_for_topics_.empty()) {
    std::string missing;
    if (!recorder_->WaitForTopics(wait_for_topics_, wait_for_topics_s_, &missing)) {
      log().Error() << "wait_for_topics: expected every topic subscribed within "
                    << wait_for_topics_s_ << " s, not subscribed: " << missing;
      recorder_->Stop();
      return CallbackReturn::kFailure;
    }
  }
  log().Info() << "recording to " << recorder_->stats().files.back();
  return CallbackReturn::kSuccess;
}

CallbackReturn RecorderComponent::OnDeactivate() {
  std::string error;
  const bool ok = recorder_->Stop(&error);
  const RecorderStats s = recorder_->stats();
  log().Info() << "recorded " << s.recorded << " samples on " << s.topics.size() << " topics ("
               << s.tapped << " taken from this container's publishers), " << s.dropped
               << " dropped, " << s.bytes << " bytes in " << s.files.size() << " file(s)";
  if (s.unserialisable > 0) {
    log().Error() << s.unserialisable << " samples of this container could not be serialised";
  }
  if (!ok) log().Error() << error;
  return ok ? CallbackReturn::kSuccess : CallbackReturn::kFailure;
}

CallbackReturn RecorderComponent::OnCleanup() {
  recorder_.reset();
  return CallbackReturn::kSuccess;
}

}  // namespace magpie::recording
