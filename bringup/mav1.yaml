# Container of MAV 1: magpie_container bringup/mav1.yaml (the simulator or the real drivers
# publish its sensors; see docs/running.md).
include: common.yaml
agent_id: mav1
components:
  mission:
    parameters:
      agent_index: 0
      region_m: [0, 0, 30, 0, 30, 60, 0, 60]   # m, this MAV's third of the arena
