# Container of MAV 3: magpie_container bringup/mav3.yaml (the simulator or the real drivers
# publish its sensors; see docs/running.md).
include: common.yaml
agent_id: mav3
components:
  mission:
    parameters:
      agent_index: 2
      region_m: [60, 0, 90, 0, 90, 60, 60, 60]   # m, this MAV's third of the arena
