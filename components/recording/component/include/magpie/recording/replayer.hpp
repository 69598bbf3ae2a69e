// The replay: reads an MCAP file (streaming, McapReader) and publishes its samples back onto
// DDS with their recorded bytes, types and QoS (docs/recording.md "Replay").
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "magpie/recording/selection.hpp"

namespace magpie::runtime {
class Executor;
class SimClock;
}  // namespace magpie::runtime

namespace magpie::recording {

struct ReplayOptions {
  std::string file;
  int domain_id = 0;
  std::string qos_file;                  // magpie's QoS XML (its participant profile), or empty
  std::string participant_profile = "magpie_participant";
  double rate = 1.0;                     // x recorded speed (log time); 0: as fast as possible
  bool clock = false;                    // also publish rosgraph_msgs/Clock on rt/clock (log time)
  double clock_hz = 100.0;               // its rate, in replayed time
  TopicSelection topics;                 // over DDS names (rt/...), as the recorder's
  std::map<std::string, std::string> remap;  // DDS topic -> DDS topic ("rt/mav1/odometry" -> ...)
  double wait_for_readers_s = 0.0;       // > 0: before playing, wait up to this long until every
                                         // writer has matched a reader (late joiners miss nothing),
                                         // then matched_settle_s more: discovery is asymmetric, a
                                         // reader learns of the writer a moment after the writer
                                         // of it, and a best-effort sample sent meanwhile is lost
  double matched_settle_s = 0.25;        // [0, 10] s
  // Lockstep on the log clock, in this process (both set, or neither): instead of pacing by
  // wall time (rate is then ignored), the replay drives `lockstep_executor`, which runs on
  // `lockstep_clock`. The log is played instant by instant, an instant being consecutive
  // messages with one log time: the executor's timers due up to that time run first
  // (SpinLockstep), the clock is set to it, the instant's messages are published in log order
  // (same-process delivery is synchronous), then every callback they trigger runs (SpinSome)
  // before the next instant. So components on that executor see the log's instants and its
  // order, deterministically, as the lockstep simulation that recorded it did. Log times must be
  // on that clock's time base (the recorder component's log times in a simulation are).
  runtime::Executor* lockstep_executor = nullptr;
  runtime::SimClock* lockstep_clock = nullptr;
  // Lockstep: false: every message is an instant of its own (its callbacks run before the next
  // message is published), for showing what the grouping by instant is worth.
  bool lockstep_group_instants = true;
};

// "--remap A:=B" with ROS names (/mav1/odometry) or DDS names (rt/mav1/odometry). false with
// `error` when not of that form.
bool ParseRemap(const std::string& arg, std::map<std::string, std::string>* remap, std::string* error);

// A recorded channel's QoS (from its offered_qos_profiles metadata, first writer): reliable and
// transient-local when the YAML says so.
struct ReplayQos {
  bool reliable = false;
  bool transient_local = false;
};
ReplayQos ParseOfferedQos(const std::string& offered_qos_profiles_yaml);

struct ReplayStats {
  uint64_t published = 0;
  uint64_t skipped = 0;                  // not selected, no schema (type unknown), or failed
  std::map<std::string, uint64_t> published_by_topic;
  bool truncated = false;                // the file ended early (a cut recording)
  uint64_t instants = 0;                 // lockstep: log instants played
  uint64_t backwards = 0;                // lockstep: instants whose log time was before the clock
                                         // (played at the clock's time)
};

class Replayer {
 public:
  static std::unique_ptr<Replayer> Create(const ReplayOptions& options, std::string* error);
  ~Replayer();
  // Plays the whole file (or until `stop` becomes true). false with `error` on a bad file or a
  // DDS failure.
  bool Run(const std::atomic<bool>* stop, std::string* error);
  const ReplayStats& stats() const { return stats_; }

 private:
  explicit Replayer(const ReplayOptions& options);
  class Impl;
  ReplayOptions options_;
  std::unique_ptr<Impl> impl_;
  ReplayStats stats_;
};

}  // namespace magpie::recording
