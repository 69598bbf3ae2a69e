# Container of MAV 1: magpie_container bringup/mav1.yaml
include: common.yaml
agent_id: mav1
