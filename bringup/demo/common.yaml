# The runtime demo: every MAV runs only the example components (heartbeats over DDS).
# Keys: docs/architecture.md, "Container configuration".
domain_id: 42                 # DDS domain of the whole team [0, 232]
qos_profiles: ../qos_profiles.xml
clock: wall
log_level: info               # debug | info | warn | error
components:
  # Until the flight components land, each MAV runs the runtime's example components: a heartbeat
  # on rt/<agent>/heartbeat, and a listener following every MAV's heartbeat over DDS.
  heartbeat:
    plugin: magpie_example_talker
    parameters:
      rate_hz: 10.0           # Hz
  neighbours:
    plugin: magpie_example_listener
    parameters:
      sources: [mav1, mav2, mav3]
      log_every: 20
