# Every topic type, as ROS 2 packages (<pkg>/msg/<Type>.idl). Standard data mirrors ROS 2
# common_interfaces field for field; magpie's own types live in magpie_msgs.
file(GLOB_RECURSE idl_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.idl)
list(SORT idl_files)
magpie_generate_idl(magpie_msgs ROOT ${CMAKE_CURRENT_SOURCE_DIR} REGISTRY IDL_FILES ${idl_files})
magpie_generate_schemas(magpie_schemas ROOT ${CMAKE_CURRENT_SOURCE_DIR} IDL_FILES ${idl_files})
