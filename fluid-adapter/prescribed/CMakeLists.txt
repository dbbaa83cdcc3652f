# bedsim-fluid-prescribed: a real protocol peer serving a given gas state (no gas solver).
add_executable(bedsim-fluid-prescribed main.cpp prescribed_gas.cpp)
target_include_directories(bedsim-fluid-prescribed PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bedsim-fluid-prescribed PRIVATE bedsim_wire bedsim_config CLI11::CLI11 fmt::fmt)
bedsim_target_options(bedsim-fluid-prescribed)
