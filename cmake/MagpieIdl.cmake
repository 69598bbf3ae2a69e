# magpie_generate_idl(<target> IDL_FILES <a.idl> ... [INCLUDE_DIRS <dir> ...])
#
# Runs fastddsgen (-cs -typeros2 -typeobject) on each IDL file at build time, into
# <build>/generated/<target>/, and builds the result as the static library <target>.
# Generated code never lands in the source tree and gets no warnings flags of ours.
find_program(MAGPIE_FASTDDSGEN fastddsgen REQUIRED)

function(magpie_generate_idl target)
  cmake_parse_arguments(ARG "" "" "IDL_FILES;INCLUDE_DIRS" ${ARGN})
  set(out_dir ${CMAKE_BINARY_DIR}/generated/${target})
  set(generated_sources)
  set(include_flags)
  foreach(dir ${ARG_INCLUDE_DIRS})
    list(APPEND include_flags -I ${dir})
  endforeach()
  foreach(idl ${ARG_IDL_FILES})
    get_filename_component(idl_abs ${idl} ABSOLUTE)
    get_filename_component(stem ${idl} NAME_WE)
    set(outputs ${out_dir}/${stem}.h ${out_dir}/${stem}.cxx
                ${out_dir}/${stem}PubSubTypes.h ${out_dir}/${stem}PubSubTypes.cxx
                ${out_dir}/${stem}TypeObject.h ${out_dir}/${stem}TypeObject.cxx)
    add_custom_command(
      OUTPUT ${outputs}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
      COMMAND ${MAGPIE_FASTDDSGEN} -cs -typeros2 -typeobject -replace ${include_flags}
              -d ${out_dir} ${idl_abs}
      DEPENDS ${idl_abs} ${ARG_IDL_FILES}
      COMMENT "fastddsgen ${stem}.idl"
      VERBATIM)
    list(APPEND generated_sources ${out_dir}/${stem}.cxx ${out_dir}/${stem}PubSubTypes.cxx
                ${out_dir}/${stem}TypeObject.cxx)
  endforeach()
  add_library(${target} STATIC ${generated_sources})
  target_include_directories(${target} SYSTEM PUBLIC ${out_dir})
  target_link_libraries(${target} PUBLIC fastrtps fastcdr)
  # fastddsgen's output is not ours to lint; keep the build log clean of its warnings.
  target_compile_options(${target} PRIVATE -w)
endfunction()
