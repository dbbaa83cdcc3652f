# Integration tests of bedsimFoam (fluid-adapter/openfoam): each test launches the solver as
# a child process on a scratch copy of a case and plays the DEM over a real hub socket.
# They skip (GTEST_SKIP) when bedsimFoam was not built.
if(NOT BEDSIM_INTEGRATION_TESTS)
  return()
endif()
if(NOT TARGET bedsim_wire)
  return()
endif()
bedsim_add_tests(fluid integration bedsim_wire bedsim_dem)
if(TARGET bedsimFoam)
  add_dependencies(bedsim_fluid_tests bedsimFoam)
endif()
