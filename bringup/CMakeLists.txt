# bringup/ holds configuration only (container YAML, QoS XML, scenarios); nothing to build.
