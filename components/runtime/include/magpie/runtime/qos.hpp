// Named QoS profiles, loaded from bringup/qos_profiles.xml. Components never build QoS inline:
// they ask for "sensor", "state", "command", "latched" or "mission_command" (see docs/qos.md
// for each intent).
#pragma once

#include <string>
#include <vector>

namespace magpie::runtime {

// The profile names every magpie XML file must define (as data_writer and data_reader profiles).
const std::vector<std::string>& StandardQosProfiles();

// Loads the XML file into Fast DDS's profile manager once per process (later calls with the same
// path are no-ops). Returns false with a message naming the file on failure.
bool LoadQosProfiles(const std::string& xml_path, std::string* error);

}  // namespace magpie::runtime
