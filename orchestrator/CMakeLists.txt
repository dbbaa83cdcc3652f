# The bedsim command: run, check, resume, replay, sweep, plot.
file(GLOB BEDSIM_ORCH_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER BEDSIM_ORCH_SRCS EXCLUDE REGEX "/main\\.cpp$")
if(BEDSIM_ORCH_SRCS)
  add_library(bedsim_orch STATIC ${BEDSIM_ORCH_SRCS})
  target_include_directories(bedsim_orch PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(bedsim_orch PUBLIC bedsim_wire bedsim_config tomlplusplus::tomlplusplus fmt::fmt
                                           spdlog::spdlog CLI11::CLI11)
  bedsim_target_options(bedsim_orch)
  add_executable(bedsim ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  target_link_libraries(bedsim PRIVATE bedsim_orch)
  bedsim_target_options(bedsim)
endif()
# bedsim plot runs this script with Debian's matplotlib; it lands next to the programs.
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/plot/bedsim_plot.py ${CMAKE_BINARY_DIR}/bin/bedsim_plot.py COPYONLY)
