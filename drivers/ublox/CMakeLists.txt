# u-blox GNSS driver (docs/hardware.md, "GNSS (u-blox)"). magpie_ublox: UBX framing, the
# streaming parser, message decoders/encoders, epoch assembly and the NavSatFix mapping (pure:
# no DDS, no termios); component/: the serial-port driver and its plugin; tools/: the fuzzer.
magpie_add_library(magpie_ublox
  SOURCES src/ubx.cpp src/messages.cpp src/fix.cpp src/stream.cpp)

add_subdirectory(component)
add_subdirectory(tools)
