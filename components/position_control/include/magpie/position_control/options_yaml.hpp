// PositionControllerOptions from YAML (bringup/config/position_control.yaml). The document's
// top-level key `position_control` holds the fields with the same names and nesting as the
// structs (model, nmpc, observer, agents); vectors are sequences. Only keys present are applied,
// so loading a common file and then a per-MAV file layers them. Unknown keys, wrong types and
// invalid values are errors that name the source, key and value.
#pragma once

#include <string>

#include "magpie/position_control/position_controller.hpp"

namespace magpie::control {

// Applies the YAML text onto *options. Returns "" on success, else the error message; on error
// *options is unchanged. `source` names the text in messages (e.g. its file path).
std::string ApplyPositionControllerYaml(const std::string& yaml_text, const std::string& source,
                                        PositionControllerOptions* options);

// Reads the file and applies it (same contract).
std::string LoadPositionControllerYaml(const std::string& path,
                                       PositionControllerOptions* options);

}  // namespace magpie::control
