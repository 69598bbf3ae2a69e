#include "magpie/runtime/link_emulation.hpp"

#include <algorithm>
#include <cmath>
#include <regex>

namespace magpie::runtime {
namespace {

constexpr int64_t kNsPerMs = 1000000;
constexpr int64_t kNsPerSec = 1000000000;
// A reliable sample is given up on after this many lost attempts (never reached for loss < 1).
constexpr int kMaxAttempts = 1000;

uint64_t Fnv1a(uint64_t h, const std::string& s) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

uint64_t Mix(uint64_t x) {  // splitmix64's finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Uniform in [0, 1) from the fate's inputs.
double Uniform(uint64_t agent_seed, uint64_t writer_key, uint64_t sequence, int attempt) {
  const uint64_t h = Mix(Mix(Mix(agent_seed ^ writer_key) ^ sequence) ^ static_cast<uint64_t>(attempt));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

bool Probability(double p) { return std::isfinite(p) && p >= 0.0 && p <= 1.0; }

}  // namespace

std::string ValidateLinkEmulation(const LinkEmulationOptions& o) {
  auto show = [](double v) { return std::to_string(v); };
  if (!Probability(o.loss)) return "loss: expected a probability in [0, 1], got " + show(o.loss);
  if (!std::isfinite(o.latency_ms) || o.latency_ms < 0.0 || o.latency_ms > 60000.0) {
    return "latency_ms: expected a delay in [0, 60000] ms, got " + show(o.latency_ms);
  }
  if (!std::isfinite(o.retry_ms) || o.retry_ms <= 0.0 || o.retry_ms > 60000.0) {
    return "retry_ms: expected a period in (0, 60000] ms, got " + show(o.retry_ms);
  }
  try {
    std::regex check(o.topics);
  } catch (const std::regex_error& e) {
    return "topics: expected a regular expression, got '" + o.topics + "' (" + e.what() + ")";
  }
  for (size_t i = 0; i < o.outages.size(); ++i) {
    const LinkOutage& u = o.outages[i];
    const std::string at = "outages[" + std::to_string(i) + "].";
    if (u.agent.empty()) return at + "agent: expected an agent id, got nothing";
    if (!std::isfinite(u.start_s) || u.start_s < 0.0) {
      return at + "start_s: expected a time >= 0 s, got " + show(u.start_s);
    }
    if (!std::isfinite(u.end_s) || u.end_s <= u.start_s) {
      return at + "end_s: expected a time after start_s (" + show(u.start_s) + " s), got " +
             show(u.end_s);
    }
    if (!Probability(u.loss)) {
      return at + "loss: expected a probability in [0, 1], got " + show(u.loss);
    }
  }
  return {};
}

bool LinkEmulator::Applies(const LinkEmulationOptions& options, const std::string& topic) {
  return options.enabled() && std::regex_match(topic, std::regex(options.topics));
}

LinkEmulator::LinkEmulator(const LinkEmulationOptions& options, const std::string& reader_agent,
                           const std::string& topic, bool reliable, int64_t start_ns)
    : options_(options),
      reader_agent_(reader_agent),
      reliable_(reliable),
      start_ns_(start_ns),
      latency_ns_(static_cast<int64_t>(std::llround(options.latency_ms * kNsPerMs))),
      retry_ns_(std::max<int64_t>(1, static_cast<int64_t>(std::llround(options.retry_ms * kNsPerMs)))),
      agent_seed_(Fnv1a(Mix(options.seed), reader_agent)) {
  (void)topic;  // one radio per agent: the writer's GUID already tells topics apart
}

double LinkEmulator::LossAt(int64_t t_ns, const std::string& writer_agent) const {
  double through = 1.0 - options_.loss;
  const double t_s = static_cast<double>(t_ns - start_ns_) / kNsPerSec;
  for (const LinkOutage& u : options_.outages) {
    if (t_s < u.start_s || t_s >= u.end_s) continue;
    if (u.agent == reader_agent_ || u.agent == writer_agent) through *= 1.0 - u.loss;
  }
  return 1.0 - through;
}

int64_t LinkEmulator::TotalOutageEnd(int64_t t_ns, const std::string& writer_agent) const {
  int64_t end = t_ns;
  bool moved = true;
  while (moved) {  // back-to-back outages: follow them to the last one's end
    moved = false;
    const double t_s = static_cast<double>(end - start_ns_) / kNsPerSec;
    for (const LinkOutage& u : options_.outages) {
      if (u.loss < 1.0 || t_s < u.start_s || t_s >= u.end_s) continue;
      if (u.agent != reader_agent_ && u.agent != writer_agent) continue;
      end = start_ns_ + static_cast<int64_t>(std::ceil(u.end_s * kNsPerSec));
      moved = true;
    }
  }
  return end;
}

LinkEmulator::Verdict LinkEmulator::OnSample(int64_t now_ns, const std::string& writer_agent,
                                             uint64_t writer_key, uint64_t sequence) {
  Verdict v;
  v.due_ns = now_ns;
  if (!writer_agent.empty() && writer_agent == reader_agent_) return v;  // same agent: on board
  ++stats_.samples;
  if (!reliable_) {
    if (Uniform(agent_seed_, writer_key, sequence, 0) < LossAt(now_ns, writer_agent)) {
      ++stats_.lost;
      v.deliver = false;
      return v;
    }
    v.due_ns = now_ns + latency_ns_;
  } else {
    // Repeated until an attempt gets through; a total outage holds it until the outage ends.
    int64_t t = now_ns;
    for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
      t = TotalOutageEnd(t, writer_agent);
      if (Uniform(agent_seed_, writer_key, sequence, attempt) >= LossAt(t, writer_agent)) break;
      ++stats_.retried;
      t += retry_ns_;
    }
    int64_t& last = last_due_ns_[writer_key];
    v.due_ns = std::max(last, t + latency_ns_);
    last = v.due_ns;
  }
  if (v.due_ns > now_ns) ++stats_.delayed;
  return v;
}

}  // namespace magpie::runtime
