# Fluid backends: each is a separate program speaking the coupling protocol.
#   prescribed/  bedsim-fluid-prescribed: a given uniform or tabulated gas state
#   builtin/     bedsim-fluid: a fast volume-averaged model without OpenFOAM
#   openfoam/    bedsimFoam: an OpenFOAM v1912 solver (needs the prepared headers)
foreach(backend prescribed builtin openfoam)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${backend}/CMakeLists.txt)
    add_subdirectory(${backend})
  endif()
endforeach()
