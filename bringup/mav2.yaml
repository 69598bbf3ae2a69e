# Container of MAV 2: magpie_container bringup/mav2.yaml (the simulator or the real drivers
# publish its sensors; see docs/running.md).
include: common.yaml
agent_id: mav2
components:
  mission:
    parameters:
      agent_index: 1
      region_m: [30, 0, 60, 0, 60, 60, 30, 60]   # m, this MAV's third of the arena
