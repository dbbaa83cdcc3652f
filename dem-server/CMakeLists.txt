# The DEM library (shape, contact, heat, coupling, engine, io) and the bedsim-dem server.
set(BEDSIM_DEM_ROOMS shape contact heat coupling engine io)
set(BEDSIM_DEM_SRCS "")
foreach(room ${BEDSIM_DEM_ROOMS})
  file(GLOB room_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/*.cpp)
  list(APPEND BEDSIM_DEM_SRCS ${room_srcs})
endforeach()

if(NOT BEDSIM_DEM_SRCS)
  return()
endif()
add_library(bedsim_dem STATIC ${BEDSIM_DEM_SRCS})
target_include_directories(bedsim_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The limits' gas estimates (io/limits.cpp) use the air properties the fluid backends share
# (fluid-adapter/common/gas_properties.hpp, header only).
target_include_directories(bedsim_dem PRIVATE ${PROJECT_SOURCE_DIR}/fluid-adapter)
target_link_libraries(bedsim_dem PUBLIC bedsim_config Eigen3::Eigen OpenMP::OpenMP_CXX fmt::fmt spdlog::spdlog
                                        tomlplusplus::tomlplusplus)
# Determinism and IEEE semantics: no fast-math, no contraction across statements.
target_compile_options(bedsim_dem PUBLIC -fno-fast-math -ffp-contract=off)
bedsim_target_options(bedsim_dem)

file(GLOB BEDSIM_DEM_SERVER_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*.cpp)
if(BEDSIM_DEM_SERVER_SRCS)
  add_executable(bedsim-dem ${BEDSIM_DEM_SERVER_SRCS})
  target_link_libraries(bedsim-dem PRIVATE bedsim_dem bedsim_wire CLI11::CLI11)
  bedsim_target_options(bedsim-dem)
endif()
