bedsim_add_tests(integration integration bedsim_dem)
target_include_directories(bedsim_integration_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(bedsim_integration_tests bedsim bedsim-dem bedsim-fluid-prescribed)
