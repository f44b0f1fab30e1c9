add_library(pw_prep_acquisition STATIC commands.cpp)
target_include_directories(pw_prep_acquisition PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_acquisition PUBLIC pw::core CLI11::CLI11 PRIVATE pw::warnings)
