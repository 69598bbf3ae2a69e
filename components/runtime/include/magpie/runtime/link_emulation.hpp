// WiFi emulation between agents: packet loss, latency and outages applied to the samples a
// container receives from other agents, decided per receiving reader and per sample.
//
// Where it sits, and why there: on the receiving side of the runtime, between DDS and the
// component callbacks (SubscriptionBase), not in a Fast DDS transport. The in-process mission
// delivers samples between participants of one process without any transport (Fast DDS
// intra-process delivery), and in --processes mode the simulator's onboard traffic (camera, IMU)
// shares the shared-memory transport with the team traffic; a transport decorator would either
// see nothing or make the onboard links lossy too. At the reader, each (writer agent, reader
// agent) pair is one link, the decision is seeded and made in take order, so lockstep runs stay
// deterministic, and the same code runs in both modes. A sample's fate is a hash of the seed,
// the receiving agent, the writer and the sample's sequence number, not a draw in take order:
// every reader of one agent (one radio) sees the same sample lost or not, as one packet on air. The kernel-level check (nftables drops
// between network namespaces) exercises the DDS protocol itself (docs/qos.md).
//
// Model (docs/qos.md, "WiFi emulation"):
//   - every sample of a matching topic from another agent is lost with probability `loss`,
//     independently per receiving reader (a broadcast reaches some agents and not others);
//   - a sample that gets through arrives `latency_ms` later (on the container's clock);
//   - reliable topics do not lose samples: each lost attempt is repeated after `retry_ms` (the
//     writer's heartbeat period), and samples of one writer stay in order;
//   - an outage of agent X from start_s to end_s drops samples from and to X with its own loss
//     rate (1.0: nothing gets through), on top of the base loss.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace magpie::runtime {

struct LinkOutage {
  std::string agent;     // whose traffic (from and to it) is affected
  double start_s = 0.0;  // seconds on the container's clock since it started
  double end_s = 0.0;    // > start_s
  double loss = 1.0;     // [0, 1]: probability a sample is dropped meanwhile
};

struct LinkEmulationOptions {
  double loss = 0.0;          // [0, 1]: probability a sample is lost on one link
  double latency_ms = 0.0;    // >= 0: one-way delay of every sample that gets through
  double retry_ms = 100.0;    // > 0: reliable topics repeat a lost sample after this
  uint64_t seed = 1;          // with the receiving agent, writer and sequence number: each fate
  std::string topics = "rt/swarm/.*";  // ECMAScript regex over the full topic name
  std::vector<LinkOutage> outages;
  // Anything to emulate at all (off: the runtime does not look at samples).
  bool enabled() const { return loss > 0.0 || latency_ms > 0.0 || !outages.empty(); }
};

// Checks ranges; returns an empty string when valid, else what is wrong ("loss: expected a
// probability in [0, 1], got 1.5").
std::string ValidateLinkEmulation(const LinkEmulationOptions& options);

// Counters of one reader (or summed over a container's readers).
struct LinkStats {
  uint64_t samples = 0;  // samples from other agents that went through the emulation
  uint64_t lost = 0;     // dropped (best-effort topics)
  uint64_t retried = 0;  // lost attempts repeated (reliable topics)
  uint64_t delayed = 0;  // delivered later than taken
  LinkStats& operator+=(const LinkStats& o) {
    samples += o.samples;
    lost += o.lost;
    retried += o.retried;
    delayed += o.delayed;
    return *this;
  }
};

// The decisions of one reader. Plain C++: no DDS, unit-tested directly.
class LinkEmulator {
 public:
  // `reader_agent`: the agent the reader belongs to; `start_ns`: the container's clock when it
  // started (outage times count from there).
  LinkEmulator(const LinkEmulationOptions& options, const std::string& reader_agent,
               const std::string& topic, bool reliable, int64_t start_ns);

  // Whether a topic is emulated under these options.
  static bool Applies(const LinkEmulationOptions& options, const std::string& topic);

  struct Verdict {
    bool deliver = true;
    int64_t due_ns = 0;  // when to hand the sample to the callback (>= now_ns)
  };
  // A sample taken at `now_ns` written by `writer_agent` ("" if unknown: base loss only; the
  // reader's own agent: never emulated) through writer `writer_key` (a hash of its GUID; keeps
  // a reliable writer's samples in order) with that writer's `sequence` number.
  Verdict OnSample(int64_t now_ns, const std::string& writer_agent, uint64_t writer_key,
                   uint64_t sequence);

  const LinkStats& stats() const { return stats_; }

 private:
  // Probability of losing one attempt at `t_ns` between `writer_agent` and this reader.
  double LossAt(int64_t t_ns, const std::string& writer_agent) const;
  // End of the total outage (loss 1) covering `t_ns` for this link, or t_ns if none.
  int64_t TotalOutageEnd(int64_t t_ns, const std::string& writer_agent) const;

  LinkEmulationOptions options_;
  std::string reader_agent_;
  bool reliable_;
  int64_t start_ns_;
  int64_t latency_ns_;
  int64_t retry_ns_;
  uint64_t agent_seed_;  // seed and receiving agent, hashed
  std::map<uint64_t, int64_t> last_due_ns_;  // reliable: per writer, keeps its samples in order
  LinkStats stats_;
};

}  // namespace magpie::runtime
