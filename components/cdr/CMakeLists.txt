# magpie_cdr: the ros2idl schema parser, the CDR printer (the spy's echo) and the sample checks
# every receiver runs on the wire bytes (the runtime's guarded types). Pure C++17, no DDS.
magpie_add_library(magpie_cdr SOURCES src/idl_types.cpp src/cdr_printer.cpp src/sample_check.cpp)
