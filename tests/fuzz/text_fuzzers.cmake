# Fuzz targets of the text parsers: wall config, scene, camera path, bias table, transforms,
# correspondences, camera intrinsics and poses. Corpora: tests/fuzz/corpus/fuzz_text_<name>,
# seeded from config/ and the examples in docs/formats.
find_package(Eigen3 REQUIRED NO_MODULE)
set(dir ${CMAKE_CURRENT_SOURCE_DIR}/text)
pw_add_fuzzer(fuzz_text_wall_config SOURCES ${dir}/wall_config_fuzzer.cpp DEPS pw::wall)
pw_add_fuzzer(fuzz_text_scene SOURCES ${dir}/scene_fuzzer.cpp DEPS pw::prep_acquisition)
pw_add_fuzzer(fuzz_text_camera_path SOURCES ${dir}/camera_path_fuzzer.cpp DEPS pw::viewer)
pw_add_fuzzer(fuzz_text_bias_table SOURCES ${dir}/bias_table_fuzzer.cpp DEPS pw::prep_acquisition)
pw_add_fuzzer(fuzz_text_transforms SOURCES ${dir}/transforms_fuzzer.cpp DEPS pw::prep_transforms)
# The pick and camera parsers are compiled in directly: the registration library would bring PCL
# into the fuzz build.
pw_add_fuzzer(fuzz_text_correspondences
              SOURCES ${dir}/correspondences_fuzzer.cpp
                      ${PROJECT_SOURCE_DIR}/preprocess/registration/correspondences.cpp
              DEPS pw::core Eigen3::Eigen nlohmann_json::nlohmann_json)
pw_add_fuzzer(fuzz_text_camera_files
              SOURCES ${dir}/camera_files_fuzzer.cpp
                      ${PROJECT_SOURCE_DIR}/preprocess/registration/camera_model.cpp
              DEPS pw::core Eigen3::Eigen nlohmann_json::nlohmann_json)
foreach(t fuzz_text_wall_config fuzz_text_scene fuzz_text_camera_path fuzz_text_bias_table
          fuzz_text_transforms fuzz_text_correspondences fuzz_text_camera_files)
  target_include_directories(${t} PRIVATE ${dir} ${PROJECT_SOURCE_DIR}/preprocess)
endforeach()
