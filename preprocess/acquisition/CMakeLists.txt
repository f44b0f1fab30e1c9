# Simulated acquisition (scene files, ray casting, effects, ground truth), the simulated
# omnidirectional capture of paper 002 with its fiducial pose refinement, and the rtpi scan
# tools of paper 000 section 3 (histogram, cut, equalize, bias calibration and correction).
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(pw_prep_acquisition STATIC
            commands.cpp
            plane_fit.cpp plane_fit.h
            intensity_tools.cpp intensity_tools.h
            bias.cpp bias.h
            geometry.cpp geometry.h
            scene.cpp scene.h
            rng.h
            simulate.cpp simulate.h
            parallel.h
            omni_capture.cpp omni_capture.h
            capture_refine.cpp capture_refine.h)
target_include_directories(pw_prep_acquisition PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_acquisition
                      PUBLIC pw::core pw::io pw::image pw::soi CLI11::CLI11
                      PRIVATE pw::warnings Eigen3::Eigen PkgConfig::TOMLPP nlohmann_json::nlohmann_json
                              Threads::Threads)
add_library(pw::prep_acquisition ALIAS pw_prep_acquisition)
