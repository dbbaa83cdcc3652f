# Unit tests of the wire (label unit: fast, also run under ASan + UBSan). The tests that run
# real processes are in integration/.
bedsim_add_tests(wire unit bedsim_wire)
target_include_directories(bedsim_wire_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_subdirectory(integration)
