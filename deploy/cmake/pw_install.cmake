# `cmake --install build --prefix P`: the three tools in P/bin, the image module beside them in
# P/lib (where common/image looks for it: the executable's ../lib), the shipped configs and the
# documentation in P/share, and the shared library as a CMake package:
#   find_package(pointwall CONFIG REQUIRED)  ->  pw::core, pw::io, pw::octree, ... (one per common/ module)
# with its headers in P/include/pointwall (included as "core/result.h", "io/reader.h", ...).
include(CMakePackageConfigHelpers)

install(TARGETS pw-prep pw-server pw-client RUNTIME DESTINATION bin)
install(TARGETS pw_image_oiio LIBRARY DESTINATION lib)

get_property(pw_common_libraries GLOBAL PROPERTY PW_COMMON_LIBRARIES)
install(TARGETS ${pw_common_libraries} EXPORT pointwallTargets ARCHIVE DESTINATION lib)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/common/ DESTINATION include/pointwall
        FILES_MATCHING PATTERN "*.h")
install(EXPORT pointwallTargets NAMESPACE pw:: DESTINATION lib/cmake/pointwall)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/pointwallConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/pointwallConfig.cmake
                              INSTALL_DESTINATION lib/cmake/pointwall)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/pointwallConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/pointwallConfig.cmake
              ${PROJECT_BINARY_DIR}/pointwallConfigVersion.cmake
        DESTINATION lib/cmake/pointwall)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION share/pointwall/config)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION share/doc/pointwall)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/LICENSE
              ${PROJECT_SOURCE_DIR}/CHANGELOG.md
        DESTINATION share/doc/pointwall)
