# pw::export: models written in the formats other tools read (Potree 2.0, COPC 1.0;
# docs/interop.md).
add_library(pw_prep_export STATIC potree.h potree.cpp copc.h copc.cpp commands.cpp)
add_library(pw::export ALIAS pw_prep_export)
target_include_directories(pw_prep_export PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_export PUBLIC pw::core pw::octree CLI11::CLI11
                      PRIVATE pw::io nlohmann_json::nlohmann_json pw::warnings)
