cmake_minimum_required(VERSION 3.25)
# Release unless told otherwise (set before project(), which would create an empty entry).
if(NOT DEFINED CMAKE_BUILD_TYPE AND NOT DEFINED CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type")
endif()
# C is enabled because PCL's VTK dependency asks for MPI::MPI_C.
project(pointwall VERSION 0.5.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PW_WERROR "Treat warnings as errors" OFF)
option(PW_BUILD_TESTS "Build the tests" ON)
option(PW_FUZZ "Build libFuzzer targets (needs clang)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

add_library(pw_warnings INTERFACE)
target_compile_options(pw_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local> -Wno-unused-parameter
                       $<$<BOOL:${PW_WERROR}>:-Werror>)
add_library(pw::warnings ALIAS pw_warnings)

# Third-party packages (Debian). Each is used by one wrapper module only.
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

set(PW_SANITIZE "" CACHE STRING "Build everything with -fsanitize=<list> (address,undefined or thread)")
if(PW_SANITIZE)
  add_compile_options(-fsanitize=${PW_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${PW_SANITIZE})
endif()

if(PW_FUZZ)
  # Instrument every library for coverage-guided fuzzing; only fuzz targets are built then.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(deploy/cmake/pw_helpers.cmake)

add_subdirectory(common)
add_subdirectory(preprocess)
add_subdirectory(server)
add_subdirectory(client)
include(deploy/cmake/pw_install.cmake)

if(PW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
