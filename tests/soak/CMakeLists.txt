# Soak test of the display wall (label soak): tests/soak/wall_soak.py runs 2x2 walls of four
# local ranks under mpirun for PW_SOAK_FRAMES frames with the test renderer and
# PW_SOAK_MODEL_FRAMES frames with the model renderer, samples every rank's resident memory and
# open fds, and checks that both stay flat and that no frame was dropped or incoherent. It
# writes soak.png, soak.json and soak.md into this directory of the build tree (docs/wall.md).
# Debian's python3 carries matplotlib and numpy (deploy/setup.sh).
find_package(MPI REQUIRED COMPONENTS CXX)
set(PW_SOAK_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy and matplotlib for the soak test")
add_test(NAME wall_soak_test
         COMMAND ${PW_SOAK_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/wall_soak.py
                 --mpiexec ${MPIEXEC_EXECUTABLE} --bin-dir ${PROJECT_BINARY_DIR}/bin
                 --out ${CMAKE_CURRENT_BINARY_DIR}/wall_soak
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(wall_soak_test PROPERTIES LABELS soak TIMEOUT 3600 SKIP_RETURN_CODE 77)
# The soak test's pass/fail rules on made-up statistics and samples (each fault must be found).
add_test(NAME wall_soak_self_test
         COMMAND ${PW_SOAK_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/wall_soak.py --self-test)
set_tests_properties(wall_soak_self_test PROPERTIES LABELS unit TIMEOUT 60)
