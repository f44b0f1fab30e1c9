# Sea of Images (paper 002): soi-build, soi-verify, soi-info (docs/tools/soi.md).
add_library(pw_prep_soi STATIC commands.cpp)
target_include_directories(pw_prep_soi PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_soi PUBLIC pw::core CLI11::CLI11
                      PRIVATE pw::soi nlohmann_json::nlohmann_json pw::warnings)
add_library(pw::prep_soi ALIAS pw_prep_soi)
