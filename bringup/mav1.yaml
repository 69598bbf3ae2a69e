# Container of MAV 1: magpie_container bringup/mav1.yaml (the simulator or the real drivers
# publish its sensors; see docs/running.md).
include: common.yaml
agent_id: mav1
components:
  mission:
    parameters:
      agent_index: 0
      region_m: [0, 0, 30, 0, 30, 60, 0, 60]   # m, this MAV's third of the arena
  # The flight log (docs/recording.md): this MAV's topics and the team's, to mav1.mcap in the
  # working directory, on the recorder's own threads (images dropped first if the disk is slow).
  recorder:
    plugin: magpie_recorder
    parameters: {output_path: mav1.mcap}
