# bedsim-fluid: the built-in fluid backend, a per-column plug-flow gas model on a box grid
# (docs/fluid-builtin.md), a real protocol peer like bedsimFoam.
add_executable(bedsim-fluid main.cpp builtin_settings.cpp column_gas.cpp fields_vtk.cpp validity.cpp)
target_include_directories(bedsim-fluid PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bedsim-fluid PRIVATE bedsim_wire bedsim_config CLI11::CLI11 fmt::fmt)
bedsim_target_options(bedsim-fluid)
