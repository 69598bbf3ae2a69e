#include "magpie/gripper/hall_contact.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::gripper {
namespace {

std::string Bad(const char* field, double value, const char* expected) {
  std::ostringstream s;
  s << field << ": " << value << ", expected " << expected;
  return s.str();
}

}  // namespace

std::string HallContactOptions::Validate() const {
  if (!std::isfinite(baseline_off_mT)) return Bad("baseline_off_mT", baseline_off_mT, "finite");
  if (!std::isfinite(baseline_on_mT)) return Bad("baseline_on_mT", baseline_on_mT, "finite");
  if (!std::isfinite(change_off_mT) || std::abs(change_off_mT) < 1e-6) {
    return Bad("change_off_mT", change_off_mT, "finite with |value| >= 1e-6");
  }
  if (!std::isfinite(change_on_mT) || std::abs(change_on_mT) < 1e-6) {
    return Bad("change_on_mT", change_on_mT, "finite with |value| >= 1e-6");
  }
  if (min_contact_sensors < 1 || min_contact_sensors > 4) {
    return Bad("min_contact_sensors", min_contact_sensors, "in [1, 4]");
  }
  return "";
}

HallContact::HallContact(const HallContactOptions& options)
    : options_(options), error_(options.Validate()) {}

bool HallContact::Update(std::uint8_t magnet, const std::array<float, 4>& hall_mT,
                         HallDecision* decision) {
  bool accepted = ok();
  if (accepted && magnet > static_cast<std::uint8_t>(Magnet::kSwitchingOff)) {
    ++stats_.rejected_magnet;
    accepted = false;
  }
  if (accepted) {
    for (float h : hall_mT) {
      if (!std::isfinite(h)) {
        ++stats_.rejected_nonfinite;
        accepted = false;
        break;
      }
    }
  }
  if (accepted) {
    ++stats_.accepted;
    const auto state = static_cast<Magnet>(magnet);
    if (state == Magnet::kSwitchingOn || state == Magnet::kSwitchingOff) {
      ++stats_.held_switching;
    } else {
      const bool on = state == Magnet::kOn;
      const double baseline = on ? options_.baseline_on_mT : options_.baseline_off_mT;
      const double change = on ? options_.change_on_mT : options_.change_off_mT;
      const double sign = change > 0.0 ? 1.0 : -1.0;
      int n = 0;
      for (float h : hall_mT) {
        if ((static_cast<double>(h) - baseline) * sign > 0.5 * std::abs(change)) ++n;
      }
      decision_.hall_contacts = n;
      decision_.contact = n >= options_.min_contact_sensors;
    }
  }
  if (decision != nullptr) *decision = decision_;
  return accepted;
}

void PulseQueue::Push(std::uint8_t action, std::int64_t now_ns) {
  if (static_cast<int>(queue_.size()) >= max_queued_) {
    queue_.pop_front();
    ++dropped_;
  }
  queue_.push_back({action, now_ns});
}

std::int64_t PulseQueue::NextDueNs() const {
  if (queue_.empty()) return 0;
  const std::int64_t asked = queue_.front().asked_ns;
  return has_last_ ? std::max(asked, last_ns_ + min_interval_ns_) : asked;
}

bool PulseQueue::PopDue(std::int64_t now_ns, std::uint8_t* action) {
  if (queue_.empty() || now_ns < NextDueNs()) return false;
  const Pending p = queue_.front();
  queue_.pop_front();
  if (now_ns > p.asked_ns) ++delayed_;
  *action = p.action;
  has_last_ = true;
  last_ns_ = now_ns;
  ++sent_;
  return true;
}

}  // namespace magpie::gripper
