# magpie_spy is a DDS tool only (component/); the CDR decoder it prints with is components/cdr.
add_subdirectory(component)
