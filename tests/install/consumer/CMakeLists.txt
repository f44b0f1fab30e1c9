# A project outside pointwall that uses the installed package (tests/install/install_test.sh).
cmake_minimum_required(VERSION 3.25)
project(pointwall_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(pointwall 0.3 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pw::octree pw::io pw::core pw::soi pw::viewer)
