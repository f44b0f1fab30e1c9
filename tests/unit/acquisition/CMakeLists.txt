# unit tests of acquisition (simulation, omnidirectional capture and its pose refinement, rtpi
# tools, bias calibration, plane fit)
pw_add_test(acquisition_test
            SOURCES plane_fit_test.cpp bias_test.cpp intensity_tools_test.cpp scene_test.cpp
                    simulate_test.cpp omni_capture_test.cpp acquisition_test_util.h
            DEPS pw::prep_acquisition pw::io pw::image pw::soi nlohmann_json::nlohmann_json
            LABELS unit TIMEOUT 300)
