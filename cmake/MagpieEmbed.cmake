# cmake -DIN=<file> -DOUT=<file.cpp> -DNAMESPACE=<ns> -DNAME=<function> -P MagpieEmbed.cmake
# Writes a C++ source whose function `std::string_view NAMESPACE::NAME()` returns IN's bytes
# (web pages served by the bridge: no file lookup at run time).
file(READ "${IN}" hex HEX)
string(LENGTH "${hex}" n)
math(EXPR bytes "${n} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," body "${hex}")
string(REGEX REPLACE "(0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,)"
       "\\1\n" body "${body}")
file(WRITE "${OUT}.tmp" "// Generated from ${IN} by cmake/MagpieEmbed.cmake; do not edit.\n"
     "#include <cstddef>\n#include <string_view>\n"
     "namespace ${NAMESPACE} {\nnamespace {\nconst unsigned char kData[] = {\n${body}0x00};\n}  // namespace\n"
     "std::string_view ${NAME}();\n"
     "std::string_view ${NAME}() {\n  return std::string_view(reinterpret_cast<const char*>(kData), ${bytes});\n}\n"
     "}  // namespace ${NAMESPACE}\n")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.tmp")
