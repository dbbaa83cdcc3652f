# bedsimFoam: the OpenFOAM v1912 fluid backend (a solver application linked against Debian's
# OpenFOAM libraries). Debian ships no OpenFOAM headers: scripts/setup-openfoam-headers
# prepares them from the matching source package (lnInclude trees) under
# BEDSIM_OPENFOAM_SRC. BEDSIM_OPENFOAM (top-level): AUTO builds bedsimFoam when the headers
# and libraries are found, ON fails when they are not, OFF skips it.

if(BEDSIM_OPENFOAM STREQUAL "OFF")
  message(STATUS "bedsimFoam: skipped (BEDSIM_OPENFOAM=OFF)")
  return()
endif()

set(BEDSIM_OPENFOAM_SRC "/var/cache/bedsim/openfoam-v1912/src"
    CACHE PATH "OpenFOAM v1912 src/ tree with lnInclude directories (from scripts/setup-openfoam-headers)")
set(BEDSIM_OPENFOAM_LIBDIR "/usr/lib" CACHE PATH "Directory of libOpenFOAM.so, libfiniteVolume.so, ...")

set(_foam_missing "")
set(_foam_includes "")
foreach(lib OpenFOAM OSspecific/POSIX finiteVolume meshTools)
  set(dir ${BEDSIM_OPENFOAM_SRC}/${lib}/lnInclude)
  if(IS_DIRECTORY ${dir})
    list(APPEND _foam_includes ${dir})
  else()
    list(APPEND _foam_missing "headers ${dir}")
  endif()
endforeach()
foreach(h fvCFD.H pisoControl.H)
  if(NOT EXISTS ${BEDSIM_OPENFOAM_SRC}/finiteVolume/lnInclude/${h})
    list(APPEND _foam_missing "header finiteVolume/lnInclude/${h}")
  endif()
endforeach()

set(_foam_libs "")
foreach(lib finiteVolume meshTools OpenFOAM)
  find_library(BEDSIM_OPENFOAM_LIB_${lib} NAMES ${lib} PATHS ${BEDSIM_OPENFOAM_LIBDIR} NO_DEFAULT_PATH)
  if(BEDSIM_OPENFOAM_LIB_${lib})
    list(APPEND _foam_libs ${BEDSIM_OPENFOAM_LIB_${lib}})
  else()
    list(APPEND _foam_missing "library lib${lib}.so in ${BEDSIM_OPENFOAM_LIBDIR}")
  endif()
endforeach()

if(NOT TARGET bedsim_wire)
  list(APPEND _foam_missing "the wire library bedsim_wire (proto/src)")
endif()

if(_foam_missing)
  string(REPLACE ";" ", " _foam_missing_text "${_foam_missing}")
  if(BEDSIM_OPENFOAM STREQUAL "ON")
    message(FATAL_ERROR
      "bedsimFoam: BEDSIM_OPENFOAM=ON but missing: ${_foam_missing_text}. "
      "Install the Debian package 'openfoam' and run scripts/setup (it runs "
      "scripts/setup-openfoam-headers as root), or point BEDSIM_OPENFOAM_SRC / "
      "BEDSIM_OPENFOAM_LIBDIR at your OpenFOAM v1912 tree, or configure with -DBEDSIM_OPENFOAM=OFF.")
  endif()
  message(STATUS "bedsimFoam: not built (BEDSIM_OPENFOAM=AUTO), missing: ${_foam_missing_text}")
  return()
endif()
message(STATUS "bedsimFoam: OpenFOAM headers ${BEDSIM_OPENFOAM_SRC}, libraries ${BEDSIM_OPENFOAM_LIBDIR}")

# One translation unit (OpenFOAM headers make each one cost 20-60 s); the .H parts are
# included by it, as in OpenFOAM's own solvers.
add_executable(bedsimFoam bedsimFoam.C)
set_source_files_properties(bedsimFoam.C PROPERTIES LANGUAGE CXX)
# common/: what the fluid backends share (the gas property polynomials)
target_include_directories(bedsimFoam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                              ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_include_directories(bedsimFoam SYSTEM PRIVATE ${_foam_includes})
# As wmake/rules (General/general, linux64Gcc/c++, General/Gcc/c++) of the Debian build:
# OPENFOAM=1912, double precision, 32-bit labels, no template repository.
target_compile_definitions(bedsimFoam PRIVATE OPENFOAM=1912 WM_DP WM_LABEL_SIZE=32 NoRepository
                                              linux64)
target_compile_options(bedsimFoam PRIVATE -m64 -pthread -ftemplate-depth-100)
# wmake links with --add-needed --no-as-needed so that libraries which only register
# run-time selectable types (schemes, boundary conditions) stay loaded.
target_link_options(bedsimFoam PRIVATE -pthread LINKER:--add-needed LINKER:--no-as-needed)
target_link_libraries(bedsimFoam PRIVATE bedsim_wire ${_foam_libs} dl m)
bedsim_target_options(bedsimFoam)
