// The emulated gripper MCU behind a pseudo-terminal (test code): McuFirmware on its own thread,
// reading and writing the pty's master side in real time; the driver opens the slave side
// (device()) as it would open /dev/ttyACM0. Frames can be lost, duplicated or corrupted in
// either direction (each frame on its own, by a seeded RNG), and the MCU reset on command.
//
// The emulator keeps a descriptor of the slave open itself (in raw mode), so the master never
// sees a hang-up while the driver has the device closed, and nothing written before the driver
// opened it is echoed back.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mcu_firmware.hpp"

namespace magpie::gripper_mcu::testing {

struct LinkFaults {
  double loss_to_host = 0.0;  // each MCU -> host frame
  double loss_to_mcu = 0.0;   // each host -> MCU frame
  double duplicate_to_host = 0.0;
  double duplicate_to_mcu = 0.0;
  double corrupt_to_host = 0.0;  // one bit flipped somewhere in the frame
  double corrupt_to_mcu = 0.0;
  uint64_t seed = 1;
};

struct PtyCounters {
  uint64_t frames_to_host = 0;  // written (after faults)
  uint64_t lost_to_host = 0;
  uint64_t duplicated_to_host = 0;
  uint64_t corrupted_to_host = 0;
  uint64_t frames_from_host = 0;  // delimited frames read
  uint64_t lost_from_host = 0;
  uint64_t duplicated_from_host = 0;
  uint64_t corrupted_from_host = 0;
};

// What the tests look at, copied under the emulator's lock.
struct McuSnapshot {
  MagnetState magnet = MagnetState::kOff;
  std::vector<FiredPulse> fired;
  uint32_t pulse_count = 0;
  bool streaming = false;
  uint16_t rate_hz = 0;
  FirmwareCounters firmware;
  PtyCounters pty;
  ParserCounters parser;                 // the MCU's parser of host frames
  int64_t last_state_write_wall_ns = 0;  // wall clock just before the last STATE's write()
  uint64_t state_writes = 0;
};

class PtyMcu {
public:
  explicit PtyMcu(FirmwareOptions firmware = {}, LinkFaults faults = {});
  ~PtyMcu();
  PtyMcu(const PtyMcu&) = delete;
  PtyMcu& operator=(const PtyMcu&) = delete;

  // False (with error()) if the pty could not be created.
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  // The slave's path (/dev/pts/N): the driver's `device`.
  const std::string& device() const { return device_; }

  // Thread-safe controls, applied by the emulator's thread at once.
  void SetFaults(const LinkFaults& faults);
  void SetContact(bool contact);
  void Reset(ResetCause cause = ResetCause::kSoftware);
  void ResetAfterNextPulse();
  void EmitStateNow();

  McuSnapshot Snapshot() const;
  // Waits (condition variable, no polling) until `pred` holds for a snapshot, at most
  // timeout_s; returns whether it held.
  bool WaitFor(const std::function<bool(const McuSnapshot&)>& pred, double timeout_s) const;

private:
  void Run();
  void ApplyCommands(int64_t now_us);  // mutex_ held
  void Wake();
  void Write(const std::vector<uint8_t>& frame, bool is_state);
  void FromHost(std::vector<uint8_t>& frame, int64_t now_us);
  McuSnapshot SnapshotLocked() const;

  std::string error_;
  std::string device_;
  int master_ = -1;
  int slave_ = -1;  // held open (see top)
  int event_fd_ = -1;
  std::thread thread_;

  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  bool stop_ = false;
  // Commands for the thread.
  bool set_contact_ = false;
  bool contact_ = false;
  bool reset_ = false;
  ResetCause reset_cause_ = ResetCause::kSoftware;
  bool reset_after_next_pulse_ = false;
  bool emit_state_ = false;
  bool set_faults_ = false;
  LinkFaults new_faults_;

  // The thread's (read by Snapshot under mutex_).
  McuFirmware firmware_;
  LinkFaults faults_;
  std::mt19937_64 rng_;
  Parser parser_;
  PtyCounters counters_;
  int64_t last_state_write_wall_ns_ = 0;
  uint64_t state_writes_ = 0;
  std::vector<uint8_t> partial_;  // bytes from the host up to the next delimiter
};

}  // namespace magpie::gripper_mcu::testing
