# A project outside pointwall that uses the installed package (tests/install/install_test.sh).
cmake_minimum_required(VERSION 3.25)
project(pointwall_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
# The version the build under test made (install_test.sh passes it): the package's version file
# must match it exactly.
find_package(pointwall ${PW_EXPECTED_VERSION} EXACT CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pw::octree pw::io pw::core pw::soi pw::viewer)
