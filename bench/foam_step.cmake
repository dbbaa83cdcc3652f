# foam_step: CFD time per coupling step of bedsimFoam on the fixed-bed and fluidized-bed
# meshes, serial and on 2 ranks (docs/performance.md, "Fluid: OpenFOAM"). Built when
# bedsimFoam is.
if(TARGET bedsimFoam AND TARGET bedsim_wire)
  bedsim_add_bench(foam_step bedsim_wire)
  target_include_directories(foam_step PRIVATE ${PROJECT_SOURCE_DIR}/tests/fluid)
  target_compile_definitions(foam_step PRIVATE BEDSIM_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                               BEDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(foam_step bedsimFoam)
endif()
