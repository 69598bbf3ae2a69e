// Gripper logic without DDS: ferrous-contact inference from the four Hall sensors around the
// electropermanent magnet (EPM), and the spacing of the EPM's switching pulses.
//
// Hall model (sim/world gripper.hpp, and the real gripper): each sensor reads a baseline flux
// density that depends on the magnet state, changed by a ferrous disc at the face. With the
// magnet ON a disc in contact lowers the reading (sim: baseline 12 mT, change -6 mT); with it
// OFF it raises it (0.5 mT, +0.3 mT). A sensor indicates contact when its reading has moved
// from the state's baseline in the direction of the expected change by more than half of it:
//   (reading - baseline) * sign(change) > |change| / 2.
// While the magnet is switching (SWITCHING_ON / SWITCHING_OFF) the readings are between the two
// models, so the previous decision is kept.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <string>

namespace magpie::gripper {

// Magnet states as in magpie_msgs/GripperState (MAGNET_*).
enum class Magnet : std::uint8_t { kOff = 0, kSwitchingOn = 1, kOn = 2, kSwitchingOff = 3 };

struct HallContactOptions {
  double baseline_off_mT = 0.5;  // reading with the magnet off, no object [mT], finite
  double baseline_on_mT = 12.0;  // reading with the magnet on, no object [mT], finite
  double change_off_mT = 0.3;    // change with a disc in contact, magnet off [mT], |.| >= 1e-6
  double change_on_mT = -6.0;    // change with a disc in contact, magnet on [mT], |.| >= 1e-6
  int min_contact_sensors = 2;   // sensors (of 4) that must indicate contact for `contact`,
                                 // [1, 4]

  // Empty if valid, else a message naming the field and the expected range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct HallDecision {
  bool contact = false;   // hall_contacts >= min_contact_sensors
  int hall_contacts = 0;  // sensors indicating contact, [0, 4]
};

struct HallContactStats {
  std::uint64_t accepted = 0;
  std::uint64_t held_switching = 0;      // samples while switching (previous decision kept)
  std::uint64_t rejected_nonfinite = 0;  // a NaN or infinite reading
  std::uint64_t rejected_magnet = 0;     // magnet state not one of MAGNET_*
};

class HallContact {
public:
  explicit HallContact(const HallContactOptions& options = HallContactOptions());
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // One MCU sample: magnet state code (MAGNET_*) and the four readings [mT]. Returns false
  // (counted, decision unchanged) for a non-finite reading or an unknown magnet code; otherwise
  // updates and returns true. *decision (if given) receives the current decision either way.
  bool Update(std::uint8_t magnet, const std::array<float, 4>& hall_mT,
              HallDecision* decision = nullptr);

  const HallDecision& decision() const { return decision_; }
  const HallContactStats& stats() const { return stats_; }
  const HallContactOptions& options() const { return options_; }

private:
  HallContactOptions options_;
  std::string error_;
  HallDecision decision_;
  HallContactStats stats_;
};

// FIFO of EPM pulses with a minimum interval between two pulses: a pulse asked too early is
// delayed until last pulse + min_interval, never dropped (unless more than max_queued wait, then
// the oldest waiting one is dropped and counted).
class PulseQueue {
public:
  // min_interval_ns >= 0, max_queued >= 1.
  PulseQueue(std::int64_t min_interval_ns, int max_queued)
      : min_interval_ns_(min_interval_ns), max_queued_(max_queued) {}

  // Queues a pulse asked at now_ns.
  void Push(std::uint8_t action, std::int64_t now_ns);
  // Time the next queued pulse may be sent; only meaningful if !empty().
  std::int64_t NextDueNs() const;
  // Pops the next pulse if one is queued and due at now_ns (and records now_ns as the time of
  // the last pulse). Returns false otherwise.
  bool PopDue(std::int64_t now_ns, std::uint8_t* action);

  bool empty() const { return queue_.empty(); }
  size_t size() const { return queue_.size(); }
  std::uint64_t sent() const { return sent_; }
  std::uint64_t delayed() const { return delayed_; }  // pulses that had to wait
  std::uint64_t dropped() const { return dropped_; }  // queue overflow

private:
  struct Pending {
    std::uint8_t action;
    std::int64_t asked_ns;
  };
  std::int64_t min_interval_ns_;
  int max_queued_;
  std::deque<Pending> queue_;
  bool has_last_ = false;
  std::int64_t last_ns_ = 0;
  std::uint64_t sent_ = 0, delayed_ = 0, dropped_ = 0;
};

}  // namespace magpie::gripper
