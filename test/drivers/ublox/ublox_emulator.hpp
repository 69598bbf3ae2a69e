// A u-blox receiver's side of the serial link, on a pty pair (test code, not flight code).
//
// The driver opens device() (the pty's slave) as it would /dev/ttyACM0. The emulator answers
// every CFG-VALSET with ACK-ACK (or ACK-NAK, or nothing), and sends navigation epochs as a
// ZED-F9P does: NAV-PVT, then NAV-HPPOSLLH of the same iTOW, for a scripted trajectory (a
// circle around an origin) whose RTK state follows a script (e.g. float for 5 epochs, then
// fixed). Epochs go out on demand (SendEpoch, from the caller's thread) or paced at rate_hz on
// the emulator's thread (StartStream). Injections corrupt one frame's payload, cut NAV-PVT
// short, or put garbage before it; the emulator adds up what a correct parser must count.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "magpie/ublox/fix.hpp"
#include "magpie/ublox/messages.hpp"
#include "magpie/ublox/ubx.hpp"

namespace magpie::ublox::testing {

enum class RtkMode { kNoFix, kSingle, kFloat, kFixed };
const char* ToString(RtkMode m);

struct Injection {
  enum Kind { kNone, kCorruptPvt, kCorruptHppos, kTruncatePvt, kGarbage };
  Kind kind = kNone;
  int garbage_bytes = 0;  // kGarbage: that many bytes (none 0xB5) before NAV-PVT
};

struct EmulatorOptions {
  double rate_hz = 10.0;  // StartStream's pace; also the iTOW step (1000 / rate_hz ms)
  bool answer_valset = true;
  bool nak = false;            // answer ACK-NAK instead of ACK-ACK
  bool high_precision = true;  // NAV-HPPOSLLH after each NAV-PVT
  double origin_lat_deg = 24.4439;  // a desert arena
  double origin_lon_deg = 54.4258;
  double origin_height_m = 20.0;  // above the ellipsoid
  double radius_m = 5.0;
  double altitude_m = 10.0;  // above the origin
  uint32_t first_itow_ms = 345'600'000;
  // From each epoch index on, the mode (sorted by index).
  std::vector<std::pair<int, RtkMode>> script = {{0, RtkMode::kFloat}, {5, RtkMode::kFixed}};
};

// What the receiver reports for a mode: hAcc / vAcc [mm].
struct ModeAccuracy {
  uint32_t h_acc_mm;
  uint32_t v_acc_mm;
};
ModeAccuracy AccuracyOf(RtkMode m);

// What the emulator did, and what a correct parser must have counted for it.
struct EmulatorCounters {
  uint64_t valsets = 0;
  uint64_t acks = 0;
  uint64_t naks = 0;
  uint64_t epochs = 0;
  uint64_t bytes = 0;
  Valset last_valset;
  // Expected of the driver's parser for the injections so far.
  uint64_t checksum_errors = 0;
  uint64_t truncated_frames = 0;
  uint64_t discarded_bytes = 0;
  uint64_t resyncs = 0;
  uint64_t lost_pvt = 0;    // epochs whose NAV-PVT cannot be received (no NavSatFix for them)
  uint64_t lost_hppos = 0;  // epochs published from NAV-PVT alone
};

class UbloxEmulator {
 public:
  explicit UbloxEmulator(EmulatorOptions options = {});  // throws std::runtime_error
  ~UbloxEmulator();
  UbloxEmulator(const UbloxEmulator&) = delete;
  UbloxEmulator& operator=(const UbloxEmulator&) = delete;

  const std::string& device() const { return device_; }
  const EmulatorOptions& options() const { return options_; }

  RtkMode ModeOf(int index) const;
  // The epoch's frames (NAV-PVT, NAV-HPPOSLLH) exactly as sent without injection.
  std::vector<uint8_t> EpochBytes(int index) const;
  NavPvt Pvt(int index) const;
  NavHpposllh Hppos(int index) const;
  // The position the frames encode (1e-9 deg, 0.1 mm): what a NavSatFix must carry.
  double LatitudeDeg(int index) const;
  double LongitudeDeg(int index) const;
  double HeightM(int index) const;

  // Sends epoch `index` now from the calling thread (with `injection`).
  void SendEpoch(int index, Injection injection = {});
  void SendRaw(const std::vector<uint8_t>& bytes);
  // Sends epochs [first, first + count) paced at rate_hz on the emulator's thread.
  void StartStream(int first, int count, std::map<int, Injection> injections = {});
  // Waits (condition, no polling) until the stream sent its last epoch; false on timeout.
  bool WaitStreamDone(double timeout_s);
  // Waits (condition, no polling) until `n` CFG-VALSET have been received; false on timeout.
  bool WaitValsets(uint64_t n, double timeout_s);
  // Closes the master side: the driver sees a hang-up.
  void Close();

  EmulatorCounters counters() const;

 private:
  void MakeEpoch(int index, NavPvt* pvt, NavHpposllh* hppos) const;
  void ReadLoop();
  void StreamLoop(int first, int count, std::map<int, Injection> injections);
  std::vector<uint8_t> Frame(const NavPvt& m) const;
  std::vector<uint8_t> Frame(const NavHpposllh& m) const;
  void Write(const std::vector<uint8_t>& bytes);

  EmulatorOptions options_;
  std::string device_;
  int master_ = -1;
  int slave_keep_ = -1;  // keeps the pty open (and raw) while no driver has it open
  int wake_ = -1;        // eventfd: stops the threads
  std::thread reader_;
  std::thread streamer_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;  // counters_, write order
  std::condition_variable cv_;
  bool stream_done_ = true;
  EmulatorCounters counters_;
};

}  // namespace magpie::ublox::testing
