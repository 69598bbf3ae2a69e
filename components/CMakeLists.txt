# The runtime first (after the pure CDR checks it runs on every received sample): every other
# component links it.
add_subdirectory(cdr)
add_subdirectory(runtime)
magpie_add_subdirectories(EXCLUDE cdr runtime)

# A component folder may keep its DDS adapter apart from its pure library, in
# components/<name>/component/ (the library's CMakeLists need not know the runtime); added here
# unless the folder's own CMakeLists already added it.
file(GLOB adapter_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*/component)
list(SORT adapter_dirs)
foreach(dir ${adapter_dirs})
  get_filename_component(parent ${dir} DIRECTORY)
  get_filename_component(parent_name ${parent} NAME)
  set(already_added "")
  if(NOT MAGPIE_ONLY OR parent_name IN_LIST MAGPIE_ONLY)
    get_property(already_added DIRECTORY ${parent} PROPERTY SUBDIRECTORIES)
  endif()
  if(EXISTS ${dir}/CMakeLists.txt AND (NOT MAGPIE_ONLY OR parent_name IN_LIST MAGPIE_ONLY)
     AND NOT dir IN_LIST already_added)
    add_subdirectory(${dir} ${CMAKE_CURRENT_BINARY_DIR}/${parent_name}_component)
  endif()
endforeach()
