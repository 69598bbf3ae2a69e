# cmake -DFILE=<Type.cxx> -DSTEM=<Type> -P MagpieIdlPatch.cmake
#
# fastddsgen 2.x (-typeobject) makes every default constructor of a generated type call
# register<Type>Types(), which adds the type objects of the type and of every type it contains
# to Fast DDS's TypeObjectFactory: dozens of std::map lookups and string compares under a mutex
# per nested type, per message constructed. Measured in magpie_sim without cameras: about two
# thirds of the stepping time (perf), for messages the simulator builds 1800 times a simulated
# second. The factory is a process singleton and the registration is idempotent, so once per
# process is enough: the call becomes a function-local static (thread-safe initialisation).
# Applied to the scratch copy before it is copied into the build tree's generated sources.
file(READ "${FILE}" text)
set(call "    register${STEM}Types();")
string(FIND "${text}" "${call}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "MagpieIdlPatch: '${call}' not found in ${FILE}: fastddsgen's output "
                      "changed; update cmake/MagpieIdlPatch.cmake")
endif()
string(REPLACE "${call}"
"    // Patched by cmake/MagpieIdlPatch.cmake: once per process, not per message constructed.
    static const bool magpie_types_registered = (register${STEM}Types(), true);
    (void)magpie_types_registered;"
  text "${text}")
file(WRITE "${FILE}" "${text}")
