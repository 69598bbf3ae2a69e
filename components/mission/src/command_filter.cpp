#include "magpie/mission/command_filter.hpp"

#include <algorithm>

namespace magpie::mission {

bool CommandFilter::Accept(const CommandSample& s, OperatorCommand* out, std::string* why) {
  if (why) why->clear();
  if (s.issuer.empty()) {
    ++stats_.rejected;
    if (why) *why = "issuer is empty, expected the issuer's name";
    return false;
  }
  if (s.code < static_cast<uint8_t>(Command::kStart) ||
      s.code > static_cast<uint8_t>(Command::kLand)) {
    ++stats_.rejected;
    if (why) {
      *why = "command = " + std::to_string(s.code) + " from " + s.issuer +
             ", expected 1 (start) .. 5 (land)";
    }
    return false;
  }
  if (!s.target.empty() && s.target != agent_id_) {
    ++stats_.other_target;
    return false;
  }
  auto& seen = seen_[s.issuer];
  const std::pair<uint32_t, int64_t> key(s.sequence, s.stamp_ns);
  if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
    ++stats_.duplicates;
    return false;
  }
  seen.push_back(key);
  if (seen.size() > kRemembered) seen.pop_front();
  ++stats_.accepted;
  out->command = static_cast<Command>(s.code);
  out->issuer = s.issuer;
  out->sequence = s.sequence;
  return true;
}

}  // namespace magpie::mission
