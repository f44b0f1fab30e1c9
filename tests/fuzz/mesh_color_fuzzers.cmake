# Fuzz targets of mesh colouring: the views file (fuzz_mesh_color_views) and the triangle mesh
# reader of pw::io (fuzz_io_mesh_ply, fuzz_io_mesh_obj). The views fuzzer compiles its few
# sources itself (views, the camera model's JSON files, the rasteriser's camera) instead of
# linking the registration library with PCL and OpenCV.
find_package(Eigen3 REQUIRED NO_MODULE)
pw_add_fuzzer(fuzz_mesh_color_views
              SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mesh_color/views_fuzzer.cpp
                      ${PROJECT_SOURCE_DIR}/preprocess/mesh_color/views.cpp
                      ${PROJECT_SOURCE_DIR}/preprocess/registration/camera_model.cpp
                      ${PROJECT_SOURCE_DIR}/common/raster/raster.cpp
              DEPS pw::core Eigen3::Eigen nlohmann_json::nlohmann_json)
target_include_directories(fuzz_mesh_color_views PRIVATE ${PROJECT_SOURCE_DIR}/preprocess
                           ${PROJECT_SOURCE_DIR}/common)
if(TARGET pw_io_fuzz)
  foreach(fmt IN ITEMS ply:1 obj:2)
    string(REPLACE ":" ";" parts ${fmt})
    list(GET parts 0 name)
    list(GET parts 1 id)
    pw_add_fuzzer(fuzz_io_mesh_${name} SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mesh_color/mesh_fuzzer.cpp
                  DEPS pw_io_fuzz)
    target_compile_definitions(fuzz_io_mesh_${name} PRIVATE PW_FUZZ_MESH=${id})
  endforeach()
endif()
