# DEM scene benchmark: settled beds of the paper's cylinders (docs/performance.md).
add_executable(dem_scene_bench ${CMAKE_CURRENT_SOURCE_DIR}/dem_scene_bench.cpp)
target_link_libraries(dem_scene_bench PRIVATE bedsim_dem CLI11::CLI11)
target_compile_definitions(dem_scene_bench PRIVATE BEDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
bedsim_target_options(dem_scene_bench)
# Coupling overhead on the settled fluidized bed (docs/performance.md, "Coupling").
add_executable(coupling_bench ${CMAKE_CURRENT_SOURCE_DIR}/coupling_bench.cpp)
target_link_libraries(coupling_bench PRIVATE bedsim_dem bedsim_wire CLI11::CLI11)
target_compile_definitions(coupling_bench PRIVATE BEDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
bedsim_target_options(coupling_bench)
