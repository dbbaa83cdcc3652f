# The case contract shared by every process: reading case files (TOML) key by key against a
# documented key table, with errors that name the file, the line, the key and what was expected.
add_library(bedsim_config STATIC reader.cpp)
target_include_directories(bedsim_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bedsim_config PUBLIC tomlplusplus::tomlplusplus fmt::fmt)
set_target_properties(bedsim_config PROPERTIES POSITION_INDEPENDENT_CODE ON)
bedsim_target_options(bedsim_config)
