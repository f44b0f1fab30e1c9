# Registration, MLS denoising and photo colouring (paper 000 sections 4-5, paper 003 blending).
# PCL is included only by pcl_icp.cpp and pcl_features.cpp, OpenCV only by camera_cv.cpp; every
# header of this folder exposes Eigen and plain types only.
find_package(Eigen3 REQUIRED NO_MODULE)
# PCL's registration/features components do not need VTK; keep VTK targets off the link line.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.13 REQUIRED COMPONENTS common search kdtree registration features
             sample_consensus filters)
find_package(OpenCV REQUIRED COMPONENTS core calib3d imgproc)

# The transforms file (docs/formats/transforms.md) without any heavy dependency, so that the
# octree tools can read it.
add_library(pw_prep_transforms STATIC transforms_file.cpp transforms_file.h)
target_include_directories(pw_prep_transforms PUBLIC ${PROJECT_SOURCE_DIR}/preprocess
                           ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(pw_prep_transforms PUBLIC pw::core pw::io PRIVATE pw::warnings)
add_library(pw::prep_transforms ALIAS pw_prep_transforms)

add_library(pw_prep_registration STATIC
            commands.cpp
            kdtree.cpp kdtree.h
            rigid.cpp rigid.h
            mls.cpp mls.h
            pose_graph.cpp pose_graph.h
            correspondences.cpp correspondences.h
            register_scans.cpp register_scans.h
            robust_icp.cpp robust_icp.h
            confidence.cpp confidence.h
            pcl_align.h pcl_icp.cpp pcl_features.cpp
            camera_model.cpp camera_model.h
            camera_cv.h camera_cv.cpp
            color_blend.cpp color_blend.h
            colorize.cpp colorize.h)
target_include_directories(pw_prep_registration PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_include_directories(pw_prep_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS}
                           ${OpenCV_INCLUDE_DIRS})
target_link_libraries(pw_prep_registration
                      PUBLIC pw::core pw::io pw::image pw::prep_transforms Eigen3::Eigen CLI11::CLI11
                             nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE pw::warnings ${PCL_LIBRARIES} ${OpenCV_LIBS})
add_library(pw::prep_registration ALIAS pw_prep_registration)
# GCC 12 at -O3 reports false -Warray-bounds/-Wstringop-overflow inside Eigen's SSE loads when PCL's
# templates inline them (the diagnostics point into system headers); silence them for these files.
set_source_files_properties(pcl_icp.cpp pcl_features.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-array-bounds;-Wno-stringop-overflow")
