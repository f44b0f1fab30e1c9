# Test tree, mirroring the modules. Labels: unit, gl, mpi, realdata, fuzz.
# Tests exit 77 (GTEST_SKIP in main or a skip script) when they cannot run here; CTest reports
# them as skipped.
find_package(GTest REQUIRED)
if(PW_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()
add_subdirectory(unit)
add_subdirectory(gl)
add_subdirectory(mpi)
add_subdirectory(realdata)
add_subdirectory(bench)
add_subdirectory(e2e)
