# Test tree, mirroring the modules. Labels: unit, gl, mpi, realdata, fuzz, soak, interop.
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
add_subdirectory(soak)
add_subdirectory(realdata)
add_subdirectory(bench)
add_subdirectory(e2e)
add_subdirectory(cluster)
add_subdirectory(install)
add_subdirectory(interop)

# Every tool prints its name and the project version.
foreach(tool pw-prep pw-server pw-client)
  add_test(NAME ${tool}_version COMMAND ${tool} --version)
  set_tests_properties(${tool}_version PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "^${tool} ${PROJECT_VERSION}\n")
endforeach()
