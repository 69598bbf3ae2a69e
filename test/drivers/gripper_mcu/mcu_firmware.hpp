// The gripper MCU's firmware, emulated (test code): the MCU's side of the protocol of
// docs/hardware.md, "Gripper MCU protocol", and a model of the EPM and its Hall sensors. Pure and
// stepped with the caller's time (microseconds of a monotonic clock), so the link tests run it
// with a fake clock and PtyMcu (pty_mcu.hpp) runs it behind a pty in real time.
//
// What it does, as the real firmware must:
//   - after power-on / reset: BOOT, repeated every boot_repeat_us until a HELLO; no STATE until
//     then; the pulse capacitor charges first (no pulse within min_interval_us of booting);
//   - HELLO: HELLO_ACK, STATE streaming starts; the memory of the last sequence number is
//     cleared (a new host session);
//   - CONFIG(rate): CONFIG_ACK ok for 1..1000 Hz (the STATE rate), rejected otherwise;
//   - PULSE(seq, direction, duration): the last fired sequence number is answered "done" again
//     without firing (a resend after a lost ACK); a duration outside 1..1000 ms is "invalid";
//     while a pulse is being fired, "busy"; within min_interval_us of the last pulse (or of the
//     boot), "too soon"; otherwise the pulse fires: the magnet switches for duration_ms, then is
//     on (or off), pulse_count + 1, "done";
//   - STATE at the configured rate: MCU time, magnet state, the four Hall readings, pulses.
// The magnet is a permanent magnet: its state survives a reset.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "magpie/gripper_mcu/protocol.hpp"

namespace magpie::gripper_mcu::testing {

struct FirmwareOptions {
  uint32_t firmware_id = 0x00010002;
  uint8_t version = kProtocolVersion;
  uint32_t time_at_boot_us = 0;  // MCU clock at boot (near 2^32 to exercise the wrap)
  int64_t min_interval_us = 200'000;
  uint16_t boot_rate_hz = 50;
  int64_t boot_repeat_us = 250'000;
  bool stream = true;  // false: STATE only on EmitStateNow() (benchmark)
  // Hall model [mT]: baseline per magnet state, change with a ferrous disc on the face
  // (the simulator's defaults, sim/world GripperOptions).
  float baseline_off_mT = 0.5f;
  float baseline_on_mT = 12.0f;
  float change_off_mT = 0.3f;
  float change_on_mT = -6.0f;
  float noise_mT = 0.0f;
  uint64_t seed = 1;
};

struct FiredPulse {
  int64_t t_us = 0;
  uint16_t seq = 0;
  Direction direction = Direction::kOff;
  uint16_t duration_ms = 0;
};

struct FirmwareCounters {
  uint64_t boots = 0;
  uint64_t hellos = 0;
  uint64_t configs = 0;
  uint64_t pulses = 0;           // PULSE frames received
  uint64_t repeated_pulses = 0;  // answered from memory, not fired
  uint64_t rejected_too_soon = 0;
  uint64_t rejected_busy = 0;
  uint64_t rejected_invalid = 0;
  uint64_t states = 0;
  uint64_t ignored = 0;  // MCU-bound types received (an echo)
};

class McuFirmware {
public:
  explicit McuFirmware(FirmwareOptions options = {});

  // Power-on or reset at `now_us`: BOOT, then repeated until a HELLO.
  void PowerOn(int64_t now_us, ResetCause cause);
  void OnMessage(const Message& m, int64_t now_us);
  void Tick(int64_t now_us);
  int64_t NextDeadlineUs() const;
  // Appends the frames to send, in order, and clears them.
  void TakeOutput(std::vector<Message>* out);

  // Test controls.
  void SetContact(bool contact) { contact_ = contact; }
  // The next pulse that fires is followed by a reset before its PULSE_ACK goes out.
  void ResetAfterNextPulse() { reset_after_next_pulse_ = true; }
  void EmitStateNow(int64_t now_us) { SendState(now_us); }

  MagnetState magnet() const { return magnet_; }
  const std::vector<FiredPulse>& fired() const { return fired_; }
  uint32_t pulse_count() const { return pulse_count_; }
  uint16_t rate_hz() const { return rate_hz_; }
  bool streaming() const { return streaming_; }
  uint32_t McuTimeUs(int64_t now_us) const;
  const FirmwareCounters& counters() const { return counters_; }
  const FirmwareOptions& options() const { return options_; }

private:
  void SendState(int64_t now_us);
  float Reading(int64_t now_us);

  FirmwareOptions options_;
  std::mt19937_64 rng_;
  std::vector<Message> out_;
  int64_t boot_us_ = 0;
  bool booting_ = false;  // BOOT repeats until HELLO
  ResetCause boot_cause_ = ResetCause::kUnknown;
  int64_t next_boot_us_ = 0;
  bool streaming_ = false;
  uint16_t rate_hz_ = 50;
  int64_t next_state_us_ = 0;
  bool have_last_seq_ = false;
  uint16_t last_seq_ = 0;
  int64_t last_pulse_us_ = 0;
  uint32_t pulse_count_ = 0;
  MagnetState magnet_ = MagnetState::kOff;
  int64_t switch_start_us_ = 0;
  int64_t switch_end_us_ = 0;
  bool contact_ = false;
  bool reset_after_next_pulse_ = false;
  std::vector<FiredPulse> fired_;
  FirmwareCounters counters_;
};

}  // namespace magpie::gripper_mcu::testing
