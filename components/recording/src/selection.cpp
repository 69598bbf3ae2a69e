#include "magpie/recording/selection.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::recording {

bool TopicFilter::Init(const TopicSelection& selection, std::string* error) {
  selection_ = selection;
  include_.clear();
  try {
    for (const auto& r : selection.include) include_.emplace_back(r);
  } catch (const std::regex_error& e) {
    if (error) *error = std::string("topics: expected regular expressions, got a bad one: ") + e.what();
    return false;
  }
  has_exclude_ = !selection.exclude.empty();
  try {
    if (has_exclude_) exclude_ = std::regex(selection.exclude);
  } catch (const std::regex_error& e) {
    if (error) *error = "exclude: expected a regular expression, got '" + selection.exclude + "': " + e.what();
    return false;
  }
  return true;
}

bool TopicFilter::Selected(const std::string& topic) const {
  if (!selection_.agent.empty() && !selection_.all_agents) {
    const std::string own = "rt/" + selection_.agent + "/";
    if (topic.compare(0, own.size(), own) != 0 && topic.compare(0, 9, "rt/swarm/") != 0) return false;
  }
  if (!include_.empty()) {
    bool any = false;
    for (const auto& r : include_) any = any || std::regex_match(topic, r);
    if (!any) return false;
  }
  return !(has_exclude_ && std::regex_match(topic, exclude_));
}

const std::vector<std::string>& BulkTypes() {
  static const std::vector<std::string> types = {"sensor_msgs::msg::dds_::Image_",
                                                 "sensor_msgs::msg::dds_::CompressedImage_",
                                                 "sensor_msgs::msg::dds_::PointCloud2_"};
  return types;
}

bool IsBulkType(const std::string& dds_type) {
  const auto& types = BulkTypes();
  return std::find(types.begin(), types.end(), dds_type) != types.end();
}

namespace {
void Duration(std::ostringstream& s, const char* key, double seconds) {
  long long sec = 2147483647;
  unsigned long long nsec = 4294967295ull;
  if (seconds >= 0.0 && std::isfinite(seconds)) {
    sec = static_cast<long long>(std::floor(seconds));
    nsec = static_cast<unsigned long long>(std::llround((seconds - std::floor(seconds)) * 1e9));
    if (nsec >= 1000000000ull) {
      ++sec;
      nsec -= 1000000000ull;
    }
  }
  s << "  " << key << ":\n    sec: " << sec << "\n    nsec: " << nsec << "\n";
}
}  // namespace

std::string RosbagOfferedQosYaml(const std::vector<OfferedQos>& writers) {
  std::ostringstream s;
  for (const auto& w : writers) {
    // rmw enums: reliability 1 reliable / 2 best effort; durability 1 transient local /
    // 2 volatile; liveliness 1 automatic / 3 manual by topic; history 3 unknown.
    s << "- history: 3\n  depth: 0\n  reliability: " << (w.reliable ? 1 : 2)
      << "\n  durability: " << (w.transient_local ? 1 : 2) << "\n";
    Duration(s, "deadline", w.deadline_s);
    Duration(s, "lifespan", w.lifespan_s);
    s << "  liveliness: " << (w.manual_by_topic ? 3 : 1) << "\n";
    Duration(s, "liveliness_lease_duration", w.lease_s);
    s << "  avoid_ros_namespace_conventions: false\n";
  }
  return s.str();
}

}  // namespace magpie::recording
