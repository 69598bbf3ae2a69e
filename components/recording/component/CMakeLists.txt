# The recorder's DDS side: Recorder (pass-through readers, writer thread), its component plugin
# (magpie_recorder), the standalone command magpie_record, and the replay (magpie_replay).
magpie_add_library(magpie_recorder_lib
  SOURCES src/recorder.cpp src/recorder_component.cpp src/replayer.cpp
  PUBLIC_LIBS magpie_runtime magpie_recording magpie_schemas)
magpie_add_component_plugin(magpie_recorder SOURCES src/plugin.cpp LIBS magpie_recorder_lib)
magpie_add_executable(magpie_record SOURCES src/record_main.cpp LIBS magpie_recorder_lib)
magpie_add_executable(magpie_replay SOURCES src/replay_main.cpp LIBS magpie_recorder_lib)
