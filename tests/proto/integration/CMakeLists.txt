# Integration tests of the wire: real processes over ipc and tcp loopback. wire_test_peer is
# the stand-in process (an echoing fluid, a driving DEM, or a byte-echoing hub).
if(NOT BEDSIM_INTEGRATION_TESTS)
  return()
endif()
add_executable(wire_test_peer wire_peer.cpp)
target_include_directories(wire_test_peer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wire_test_peer PRIVATE bedsim_wire CLI11::CLI11)
bedsim_target_options(wire_test_peer)

bedsim_add_tests(wire_integration integration bedsim_wire)
target_include_directories(bedsim_wire_integration_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                                 ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_dependencies(bedsim_wire_integration_tests wire_test_peer)
