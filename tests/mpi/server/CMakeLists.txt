# MPI tests of the display wall: pw-server under mpirun on loopback with a ZeroMQ client.
# MPI is required (pw-server needs it): without mpirun these tests fail, they never vanish.
find_package(MPI REQUIRED COMPONENTS CXX)
pw_add_test(wall_mpi_test SOURCES wall_mpi_test.cpp DEPS pw::wall pw::net pw::image
            LABELS mpi TIMEOUT 900)
target_compile_definitions(wall_mpi_test PRIVATE PW_MPIEXEC="${MPIEXEC_EXECUTABLE}"
                           PW_SERVER_BIN="$<TARGET_FILE:pw-server>"
                           PW_CLIENT_BIN="$<TARGET_FILE:pw-client>")
add_dependencies(wall_mpi_test pw-server pw-client)

# The wall with the real renderer on a generated model (needs the viewer and pw-prep).
pw_add_test(wall_model_test SOURCES wall_model_test.cpp
            DEPS pw::wall pw::net pw::image pw::io pw::viewer nlohmann_json::nlohmann_json LABELS mpi
            TIMEOUT 900)
target_compile_definitions(wall_model_test PRIVATE PW_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(wall_model_test pw-server pw-prep pw-client)
# Both start `xvfb-run -a` (pw-client --interactive; tiles in windows), whose choice of display
# number is racy: never at the same time as the other tests that start a virtual X server.
set_tests_properties(wall_mpi_test wall_model_test PROPERTIES RESOURCE_LOCK xvfb)

# The Sea of Images on the wall: a tiny SOI built in the test, four ranks against the standalone.
pw_add_test(wall_soi_test SOURCES wall_soi_test.cpp
            DEPS pw::soi pw::net pw::image pw::viewer pw::wall pw::server_wall
                 nlohmann_json::nlohmann_json LABELS mpi
            TIMEOUT 300)
target_include_directories(wall_soi_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/soi)
target_compile_definitions(wall_soi_test PRIVATE PW_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(wall_soi_test pw-server pw-client)
