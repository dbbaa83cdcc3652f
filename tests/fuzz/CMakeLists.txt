# Fuzz targets (issue 12, docs/reliability.md): libFuzzer with Debian's clang, over the three
# paths that take bytes from outside: the Protobuf decoding of a wire message and its checks,
# the recording reader, and the case-file parser (the DEM's and bedsim's sections). Every input
# must end in a valid result or one of the specific errors; anything else (another exception,
# a crash, a hang, a sanitizer report) is a finding. Built only with -DBEDSIM_FUZZ=ON and clang
# (scripts/test does: build-fuzz/); the seeds are in corpus/, scripts/fuzz runs them.
if(NOT BEDSIM_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "BEDSIM_FUZZ needs clang (libFuzzer): configure with "
                      "CC=clang CXX=clang++ (Debian packages clang, libclang-rt-14-dev)")
endif()
add_custom_target(bedsim_fuzzers)
foreach(name envelope recording case)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp)
  bedsim_target_options(fuzz_${name})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(bedsim_fuzzers fuzz_${name})
endforeach()
target_link_libraries(fuzz_envelope PRIVATE bedsim_wire)
target_link_libraries(fuzz_recording PRIVATE bedsim_wire)
target_link_libraries(fuzz_case PRIVATE bedsim_dem bedsim_orch)
