# MPI tests of the display wall: pw-server under mpirun on loopback with a ZeroMQ client.
find_package(MPI COMPONENTS CXX)
if(MPIEXEC_EXECUTABLE AND TARGET pw-server AND TARGET pw-client)
  pw_add_test(wall_mpi_test SOURCES wall_mpi_test.cpp DEPS pw::wall pw::net pw::image
              LABELS mpi TIMEOUT 900)
  target_compile_definitions(wall_mpi_test PRIVATE PW_MPIEXEC="${MPIEXEC_EXECUTABLE}"
                             PW_SERVER_BIN="$<TARGET_FILE:pw-server>"
                             PW_CLIENT_BIN="$<TARGET_FILE:pw-client>")
  add_dependencies(wall_mpi_test pw-server pw-client)
endif()
