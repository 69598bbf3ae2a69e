#include "magpie/runtime/qos.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include <filesystem>
#include <mutex>
#include <set>

namespace magpie::runtime {

const std::vector<std::string>& StandardQosProfiles() {
  static const std::vector<std::string> names = {"sensor", "state", "command", "latched",
                                                      "mission_command"};
  return names;
}

bool LoadQosProfiles(const std::string& xml_path, std::string* error) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  std::error_code ec;
  const std::string canonical = std::filesystem::weakly_canonical(xml_path, ec).string();
  if (loaded.count(canonical)) return true;
  if (!std::filesystem::is_regular_file(canonical, ec)) {
    if (error) *error = xml_path + ": QoS profile file not found";
    return false;
  }
  auto* factory = eprosima::fastdds::dds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(canonical) != ReturnCode_t::RETCODE_OK) {
    if (error) *error = xml_path + ": not a valid Fast DDS XML profiles file";
    return false;
  }
  loaded.insert(canonical);
  return true;
}

}  // namespace magpie::runtime
