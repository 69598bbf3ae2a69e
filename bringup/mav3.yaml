# Container of MAV 3: magpie_container bringup/mav3.yaml (the simulator or the real drivers
# publish its sensors; see docs/running.md).
include: common.yaml
agent_id: mav3
components:
  mission:
    parameters:
      agent_index: 2
      region_m: [60, 0, 90, 0, 90, 60, 60, 60]   # m, this MAV's third of the arena
  # The flight log (docs/recording.md): this MAV's topics and the team's, to mav3.mcap in the
  # working directory, on the recorder's own threads (images dropped first if the disk is slow).
  recorder:
    plugin: magpie_recorder
    parameters: {output_path: mav3.mcap}
