# The runtime first: every other component links it.
add_subdirectory(runtime)
magpie_add_subdirectories(EXCLUDE runtime)
