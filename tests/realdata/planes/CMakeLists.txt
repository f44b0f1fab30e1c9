# Real data of preprocess/planes: our RANSAC against PCL's SACSegmentation on PCL's plane test
# cloud (../shared/data/pcl; skips when it is absent). PCL is linked by this test only.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.13 REQUIRED COMPONENTS common sample_consensus segmentation)
pw_add_test(planes_realdata_test SOURCES planes_realdata_test.cpp
            DEPS pw::prep_planes pw::io ${PCL_LIBRARIES} LABELS realdata TIMEOUT 300)
target_include_directories(planes_realdata_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# GCC 12 at -O3 reports false -Warray-bounds/-Wstringop-overflow inside Eigen's SSE loads when PCL's
# templates inline them (see preprocess/registration/CMakeLists.txt).
set_source_files_properties(planes_realdata_test.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-array-bounds;-Wno-stringop-overflow")
