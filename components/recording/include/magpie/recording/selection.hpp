// What the recorder records, and how it describes a channel the way rosbag2 does. Plain C++.
#pragma once

#include <regex>
#include <string>
#include <vector>

namespace magpie::recording {

// Topics to record (full DDS names, "rt/mav1/odometry").
struct TopicSelection {
  std::vector<std::string> include;  // ECMAScript regexes, whole-name match; empty: every topic
  std::string exclude;               // regex; empty: none
  std::string agent;                 // non-empty: only rt/<agent>/... and rt/swarm/... ...
  bool all_agents = false;           // ... unless every agent's topics are wanted
};

class TopicFilter {
 public:
  // Returns false with `error` naming the bad regex ("--topics 'rt/(': ...").
  bool Init(const TopicSelection& selection, std::string* error);
  bool Selected(const std::string& topic) const;

 private:
  TopicSelection selection_;
  std::vector<std::regex> include_;
  std::regex exclude_;
  bool has_exclude_ = false;
};

// Samples of these types are dropped first when the recorder falls behind.
bool IsBulkType(const std::string& dds_type);
const std::vector<std::string>& BulkTypes();  // every type IsBulkType() accepts

// The QoS a writer offers, as DDS discovery reports it.
struct OfferedQos {
  bool reliable = false;
  bool transient_local = false;
  double deadline_s = -1.0;   // < 0: infinite
  double lifespan_s = -1.0;   // < 0: infinite
  bool manual_by_topic = false;  // liveliness kind (else automatic)
  double lease_s = -1.0;      // < 0: infinite
};

// The channel metadata value "offered_qos_profiles" as rosbag2 writes it (a YAML list, one entry
// per writer; history unknown from discovery: 3, depth 0; infinite durations as DDS's
// 2147483647 s 4294967295 ns), so `ros2 bag play` re-offers the same QoS.
std::string RosbagOfferedQosYaml(const std::vector<OfferedQos>& writers);

}  // namespace magpie::recording
