add_library(pw_prep_octree_tools STATIC commands.cpp)
target_include_directories(pw_prep_octree_tools PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_octree_tools PUBLIC pw::core pw::octree CLI11::CLI11
                      PRIVATE pw::prep_transforms pw::planes nlohmann_json::nlohmann_json pw::warnings)
