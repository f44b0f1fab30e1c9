# pw-prep and its per-area libraries. Each area folder defines a library with its Register*
# function and the algorithms it drives (PCL and OpenCV are only included under registration/).
add_subdirectory(scan_tools)     # info, convert
add_subdirectory(octree_tools)   # oct-gen, oct-add, oct-verify
add_subdirectory(acquisition)    # simulate, rtpi-histogram/cut/equalize, bias-calibrate/correct
add_subdirectory(registration)   # denoise (MLS), rtpi-register (Horn, ICP, FPFH), colorize
add_subdirectory(planes)         # planes (paper 001 hybrid quads + points layer)
add_subdirectory(mesh_color)     # mesh-color (paper 003)
add_subdirectory(export)         # export-potree
add_subdirectory(soi)            # soi-build, soi-verify, soi-info (paper 002)

add_executable(pw-prep main.cpp command.h)
target_include_directories(pw-prep PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pw-prep PRIVATE pw_prep_scan_tools pw_prep_octree_tools pw_prep_acquisition
                      pw_prep_registration pw_prep_planes pw_prep_mesh_color pw_prep_export pw_prep_soi
                      CLI11::CLI11
                      pw::warnings)
