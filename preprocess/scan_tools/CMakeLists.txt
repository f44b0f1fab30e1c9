add_library(pw_prep_scan_tools STATIC commands.cpp)
target_include_directories(pw_prep_scan_tools PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_scan_tools PUBLIC pw::core pw::io pw::octree CLI11::CLI11
                      PRIVATE pw::planes nlohmann_json::nlohmann_json pw::warnings)
