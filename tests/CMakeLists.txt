# Unit tests (label "unit": also run under the sanitizers) and integration tests (label
# "integration": real processes over the wire). Each tests/<module>/CMakeLists.txt calls
# bedsim_add_tests(NAME LABEL LIBS...) for its *_test.cpp files. The integration modules return
# early when BEDSIM_INTEGRATION_TESTS is OFF (the sanitizer build of scripts/test runs the unit
# tests only, so it need not build the others).
# bedsim_unit_tests: every unit test executable (the sanitizer build of scripts/test builds
# this target only: the unit tests need no program of bedsim's).
add_custom_target(bedsim_unit_tests)
function(bedsim_add_tests name label)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  set(exe bedsim_${name}_tests)
  add_executable(${exe} ${srcs})
  target_link_libraries(${exe} PRIVATE GTest::gtest GTest::gtest_main ${ARGN})
  target_compile_definitions(${exe} PRIVATE BEDSIM_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                            BEDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  bedsim_target_options(${exe})
  gtest_discover_tests(${exe} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  if(label STREQUAL "unit")
    add_dependencies(bedsim_unit_tests ${exe})
  endif()
endfunction()

file(GLOB BEDSIM_TEST_MODULES LIST_DIRECTORIES true CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${BEDSIM_TEST_MODULES})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
