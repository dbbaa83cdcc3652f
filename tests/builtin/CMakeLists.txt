# Integration tests of bedsim-fluid (fluid-adapter/builtin): each test launches the backend as a
# child process on a case file in a scratch directory and plays the DEM over a real hub socket
# (the DEM dummy of tests/fluid/foam_harness.hpp); one runs `bedsim run --fluid builtin` end to
# end on the demo.
if(NOT BEDSIM_INTEGRATION_TESTS)
  return()
endif()
if(NOT TARGET bedsim_wire)
  return()
endif()
bedsim_add_tests(builtin integration bedsim_wire)
add_dependencies(bedsim_builtin_tests bedsim-fluid bedsim bedsim-dem)
