# Benchmarks (Google Benchmark and scene timings). Not tests: see docs/performance.md.
function(bedsim_add_bench name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE benchmark::benchmark ${ARGN})
  bedsim_target_options(${name})
endfunction()

file(GLOB BEDSIM_BENCH_MODULES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(module ${BEDSIM_BENCH_MODULES})
  include(${module})
endforeach()
