#include "pty_mcu.hpp"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/eventfd.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace magpie::gripper_mcu::testing {
namespace {

int64_t SteadyUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool Chance(std::mt19937_64& rng, double p) {
  return p > 0 && std::uniform_real_distribution<double>(0, 1)(rng) < p;
}

// Flips one bit of one byte before the delimiter.
void Corrupt(std::mt19937_64& rng, std::vector<uint8_t>* frame) {
  if (frame->size() < 2) return;
  const size_t at = std::uniform_int_distribution<size_t>(0, frame->size() - 2)(rng);
  (*frame)[at] ^= static_cast<uint8_t>(1u << std::uniform_int_distribution<int>(0, 7)(rng));
}

}  // namespace

PtyMcu::PtyMcu(FirmwareOptions firmware, LinkFaults faults)
    : firmware_(firmware), faults_(faults), rng_(faults.seed) {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
    error_ = std::string("posix_openpt/grantpt/unlockpt: ") + std::strerror(errno);
    return;
  }
  char name[128];
  if (::ptsname_r(master_, name, sizeof(name)) != 0) {
    error_ = std::string("ptsname: ") + std::strerror(errno);
    return;
  }
  device_ = name;
  slave_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  termios t{};
  if (slave_ < 0 || ::tcgetattr(slave_, &t) != 0) {
    error_ = device_ + ": " + std::strerror(errno);
    return;
  }
  ::cfmakeraw(&t);
  if (::tcsetattr(slave_, TCSANOW, &t) != 0) {
    error_ = device_ + ": tcsetattr: " + std::strerror(errno);
    return;
  }
  event_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (event_fd_ < 0) {
    error_ = std::string("eventfd: ") + std::strerror(errno);
    return;
  }
  firmware_.PowerOn(SteadyUs(), ResetCause::kPowerOn);
  thread_ = std::thread([this] { Run(); });
}

PtyMcu::~PtyMcu() {
  if (thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    Wake();
    thread_.join();
  }
  for (int fd : {event_fd_, slave_, master_}) {
    if (fd >= 0) ::close(fd);
  }
}

void PtyMcu::Wake() {
  const uint64_t one = 1;
  if (event_fd_ >= 0) (void)!::write(event_fd_, &one, sizeof(one));
}

void PtyMcu::SetFaults(const LinkFaults& faults) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    set_faults_ = true;
    new_faults_ = faults;
  }
  Wake();
}

void PtyMcu::SetContact(bool contact) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    set_contact_ = true;
    contact_ = contact;
  }
  Wake();
}

void PtyMcu::Reset(ResetCause cause) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    reset_ = true;
    reset_cause_ = cause;
  }
  Wake();
}

void PtyMcu::ResetAfterNextPulse() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    reset_after_next_pulse_ = true;
  }
  Wake();
}

void PtyMcu::EmitStateNow() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    emit_state_ = true;
  }
  Wake();
}

McuSnapshot PtyMcu::SnapshotLocked() const {
  McuSnapshot s;
  s.magnet = firmware_.magnet();
  s.fired = firmware_.fired();
  s.pulse_count = firmware_.pulse_count();
  s.streaming = firmware_.streaming();
  s.rate_hz = firmware_.rate_hz();
  s.firmware = firmware_.counters();
  s.pty = counters_;
  s.parser = parser_.counters();
  s.last_state_write_wall_ns = last_state_write_wall_ns_;
  s.state_writes = state_writes_;
  return s;
}

McuSnapshot PtyMcu::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return SnapshotLocked();
}

bool PtyMcu::WaitFor(const std::function<bool(const McuSnapshot&)>& pred, double timeout_s) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                      [&] { return pred(SnapshotLocked()); });
}

void PtyMcu::Write(const std::vector<uint8_t>& frame, bool is_state) {
  if (is_state) last_state_write_wall_ns_ = WallNs();
  const ssize_t n = ::write(master_, frame.data(), frame.size());
  if (n == static_cast<ssize_t>(frame.size())) {
    ++counters_.frames_to_host;
    if (is_state) ++state_writes_;
  } else {
    ++counters_.lost_to_host;  // the pty's buffer is full (nobody reading)
  }
}

void PtyMcu::FromHost(std::vector<uint8_t>& frame, int64_t now_us) {
  ++counters_.frames_from_host;
  if (Chance(rng_, faults_.loss_to_mcu)) {
    ++counters_.lost_from_host;
    return;
  }
  int copies = 1;
  if (Chance(rng_, faults_.duplicate_to_mcu)) {
    ++counters_.duplicated_from_host;
    copies = 2;
  }
  if (Chance(rng_, faults_.corrupt_to_mcu)) {
    ++counters_.corrupted_from_host;
    Corrupt(rng_, &frame);
  }
  for (int c = 0; c < copies; ++c) {
    parser_.Feed(frame.data(), frame.size(),
                 [&](const Message& m) { firmware_.OnMessage(m, now_us); });
  }
}

void PtyMcu::ApplyCommands(int64_t now_us) {
  if (set_faults_) {
    set_faults_ = false;
    faults_ = new_faults_;
  }
  if (set_contact_) {
    set_contact_ = false;
    firmware_.SetContact(contact_);
  }
  if (reset_after_next_pulse_) {
    reset_after_next_pulse_ = false;
    firmware_.ResetAfterNextPulse();
  }
  if (reset_) {
    reset_ = false;
    firmware_.PowerOn(now_us, reset_cause_);
  }
}

void PtyMcu::Run() {
  std::vector<Message> out;
  std::vector<uint8_t> frame;
  uint8_t buf[512];
  for (;;) {
    int64_t wait_us = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) return;
      const int64_t now = SteadyUs();
      ApplyCommands(now);
      firmware_.Tick(now);
      if (emit_state_) {
        emit_state_ = false;
        firmware_.EmitStateNow(now);
      }
      out.clear();
      firmware_.TakeOutput(&out);
      for (const Message& m : out) {
        const bool is_state = std::holds_alternative<State>(m);
        frame.clear();
        AppendFrame(m, &frame);
        if (Chance(rng_, faults_.loss_to_host)) {
          ++counters_.lost_to_host;
          continue;
        }
        if (Chance(rng_, faults_.corrupt_to_host)) {
          ++counters_.corrupted_to_host;
          Corrupt(rng_, &frame);
        }
        Write(frame, is_state);
        if (Chance(rng_, faults_.duplicate_to_host)) {
          ++counters_.duplicated_to_host;
          Write(frame, is_state);
        }
      }
      const int64_t deadline = firmware_.NextDeadlineUs();
      wait_us = std::clamp<int64_t>(deadline - SteadyUs(), 0, 100'000);
    }
    cv_.notify_all();

    pollfd fds[2] = {{event_fd_, POLLIN, 0}, {master_, POLLIN, 0}};
    const timespec ts{static_cast<time_t>(wait_us / 1'000'000),
                      static_cast<long>(wait_us % 1'000'000) * 1000};
    if (::ppoll(fds, 2, &ts, nullptr) < 0 && errno != EINTR) return;
    if (fds[0].revents & POLLIN) {
      uint64_t v;
      (void)!::read(event_fd_, &v, sizeof(v));
    }
    if (!(fds[1].revents & POLLIN)) continue;
    std::lock_guard<std::mutex> lock(mutex_);
    // A command given before the host wrote these bytes applies before they are read.
    ApplyCommands(SteadyUs());
    for (;;) {
      const ssize_t n = ::read(master_, buf, sizeof(buf));
      if (n <= 0) break;
      const int64_t now = SteadyUs();
      for (ssize_t i = 0; i < n; ++i) {
        partial_.push_back(buf[i]);
        if (buf[i] != 0) continue;
        if (partial_.size() > 1) FromHost(partial_, now);
        partial_.clear();
      }
    }
  }
}

}  // namespace magpie::gripper_mcu::testing
