# Container of MAV 2: magpie_container bringup/mav2.yaml
include: common.yaml
agent_id: mav2
