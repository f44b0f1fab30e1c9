# pw_add_library(NAME module SOURCES ... DEPS ... PRIVATE_DEPS ...)
# Creates target pw_<module> with alias pw::<module>; the include root is common/ so that
# headers are included as "core/result.h", "io/reader.h", ...
function(pw_add_library module)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(pw_${module} STATIC ${A_SOURCES})
  add_library(pw::${module} ALIAS pw_${module})
  target_include_directories(pw_${module} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/common>
                                                $<INSTALL_INTERFACE:include/pointwall>)
  target_link_libraries(pw_${module} PUBLIC ${A_DEPS}
                        PRIVATE $<BUILD_INTERFACE:pw::warnings> ${A_PRIVATE_DEPS})
  set_target_properties(pw_${module} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${module})
  # The modules of common/ form the installed CMake package (deploy/cmake/pw_install.cmake).
  if(CMAKE_CURRENT_SOURCE_DIR MATCHES "^${PROJECT_SOURCE_DIR}/common/")
    set_property(GLOBAL APPEND PROPERTY PW_COMMON_LIBRARIES pw_${module})
  endif()
endfunction()

# pw_add_test(NAME name SOURCES ... DEPS ... LABELS ... [TIMEOUT s])
# A GoogleTest executable registered with CTest under the given labels.
function(pw_add_test name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS} GTest::gtest GTest::gtest_main pw::warnings)
  # tests/support: helpers shared by every test (require.h).
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(${name} PRIVATE PW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             PW_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 600)
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${A_LABELS}" TIMEOUT ${A_TIMEOUT}
                       SKIP_RETURN_CODE 77)
endfunction()
