# Container of MAV 3: magpie_container bringup/mav3.yaml
include: common.yaml
agent_id: mav3
