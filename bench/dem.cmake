# DEM scene benchmark: settled beds of the paper's cylinders (docs/performance.md).
add_executable(dem_scene_bench ${CMAKE_CURRENT_SOURCE_DIR}/dem_scene_bench.cpp)
target_link_libraries(dem_scene_bench PRIVATE bedsim_dem CLI11::CLI11)
target_compile_definitions(dem_scene_bench PRIVATE BEDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
bedsim_target_options(dem_scene_bench)
