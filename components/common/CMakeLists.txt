# magpie_common: small pure helpers shared by components and the simulator (no DDS).
magpie_add_library(magpie_common
  SOURCES src/geodesy.cpp
  PUBLIC_LIBS Eigen3::Eigen)
