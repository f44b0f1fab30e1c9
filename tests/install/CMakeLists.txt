# The installed tree and CMake package (deploy/cmake/pw_install.cmake), used from outside.
add_test(NAME install_package_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install_package_test PROPERTIES LABELS e2e TIMEOUT 600)
