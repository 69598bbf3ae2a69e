# The driver on DDS: serial port (termios), reader thread, rt/<agent>/gnss/fix; and its plugin.
magpie_add_library(magpie_ublox_gnss_component
  SOURCES src/serial_port.cpp src/ublox_gnss_component.cpp
  PUBLIC_LIBS magpie_runtime magpie_ublox Threads::Threads)
magpie_add_component_plugin(magpie_ublox_gnss SOURCES src/plugin.cpp LIBS magpie_ublox_gnss_component)
