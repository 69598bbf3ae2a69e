magpie_add_subdirectories()
