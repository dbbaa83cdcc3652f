bedsim_add_tests(orchestrator integration)
target_include_directories(bedsim_orchestrator_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# The tests run the programs: build them first.
add_dependencies(bedsim_orchestrator_tests bedsim bedsim-dem bedsim-fluid-prescribed bedsim-fluid)
if(TARGET bedsimFoam)
  add_dependencies(bedsim_orchestrator_tests bedsimFoam)
endif()
