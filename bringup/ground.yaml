# The ground station's container: magpie_container bringup/ground.yaml on the operator's laptop,
# in the team's domain. The bridge (docs/operator.md) serves every topic of the team to Foxglove
# or Lichtblick (open connection > Foxglove WebSocket > ws://<laptop>:8765) and the operator page
# at http://<laptop>:8765/ (live map, agents, pause / resume / return and land / land).
include: common.yaml
agent_id: ground
components:
  # Not a MAV: none of the flight stack of common.yaml.
  state_estimation: {enabled: false}
  position_control: {enabled: false}
  object_detection: {enabled: false}
  object_tracking: {enabled: false}
  gripper: {enabled: false}
  mission: {enabled: false}
  preflight: {enabled: false}
  bridge:
    plugin: magpie_bridge_component
    parameters:
      port: 8765                                     # TCP, the WebSocket and the page
      issuer: operator                               # MissionCommand.issuer of the page's commands
      arena_boundary_m: [0, 0, 90, 0, 90, 60, 0, 60] # m, ENU, as the mission's
      drop_zone_m: [45.0, -4.0, 0.5]                 # m, box centre x, y and top z
      drop_size_m: [3.0, 3.0]                        # m
