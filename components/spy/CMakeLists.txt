# magpie_spy_printer: decodes CDR samples of any type into YAML-like text from the type's ros2idl
# schema text (magpie/msgs/schemas.hpp), for the spy tool. Pure C++17, no DDS.
magpie_add_library(magpie_spy_printer SOURCES src/cdr_printer.cpp)
