// magpie_bridge_component: the bridge (bridge.hpp) loaded into a container: a ground station's
// container (bringup/ground.yaml) or any MAV's. It serves the Foxglove WebSocket and the operator
// page on `port`, on its own participant in the container's process and its own threads.
// Parameters: docs/operator.md.
#pragma once

#include <memory>

#include "magpie/bridge/bridge.hpp"
#include "magpie/runtime/component.hpp"

namespace magpie::bridge {

// The arena from the mission's parameters (arena_boundary_m: x0, y0, x1, y1, ...; drop_zone_m:
// x, y, top z) and the box size (x, y); false and *error naming the parameter.
bool ArenaFromParameters(const std::vector<double>& boundary, const std::vector<double>& drop,
                         const std::vector<double>& drop_size, ArenaInfo* arena, std::string* error);

class BridgeComponent : public runtime::Component {
 public:
  const Bridge* bridge() const { return bridge_.get(); }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnActivate() override;
  runtime::CallbackReturn OnDeactivate() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  BridgeOptions options_;
  std::unique_ptr<Bridge> bridge_;
};

}  // namespace magpie::bridge
