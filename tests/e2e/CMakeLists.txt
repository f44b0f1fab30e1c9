# End-to-end acquisition test (docs/pipeline.md): drives the real
# build/bin/pw-prep through simulate -> bias -> denoise -> register -> colorize -> oct-gen ->
# oct-verify and checks the result against the simulation's ground truth. Label: e2e.
pw_add_test(e2e_acquisition_test SOURCES acquisition_e2e_test.cpp
            DEPS pw::prep_acquisition pw::prep_transforms pw::octree pw::io nlohmann_json::nlohmann_json
            LABELS e2e TIMEOUT 900)
add_dependencies(e2e_acquisition_test pw-prep)
# End-to-end pw-prep planes: simulate -> oct-gen -> planes --json on the facade scene, then
# info, oct-verify and pw-server --standalone --hybrid on the layer.
pw_add_test(e2e_planes_test SOURCES planes_e2e_test.cpp
            DEPS pw::planes pw::octree nlohmann_json::nlohmann_json LABELS e2e TIMEOUT 300)
add_dependencies(e2e_planes_test pw-prep)
# The test also draws the layer with pw-server --standalone --hybrid.
add_dependencies(e2e_planes_test pw-server)
# End-to-end Sea of Images capture: pw-prep simulate on the soi-office scenes (exact and noisy),
# capture-refine, and bad inputs.
pw_add_test(e2e_soi_capture_test SOURCES soi_capture_e2e_test.cpp
            DEPS pw::prep_acquisition pw::soi pw::io pw::image nlohmann_json::nlohmann_json
            LABELS e2e TIMEOUT 300)
add_dependencies(e2e_soi_capture_test pw-prep)
# End-to-end pw-prep convert --json: a two-scan PTX file to PLY and LAS.
pw_add_test(e2e_convert_test SOURCES convert_e2e_test.cpp
            DEPS pw::io nlohmann_json::nlohmann_json LABELS e2e TIMEOUT 120)
add_dependencies(e2e_convert_test pw-prep)
# End-to-end tests/bench/building_gen: a tiny building read back by the LAS reader (counts,
# bounds, closed floors, determinism, views inside rooms, bad arguments).
pw_add_test(e2e_building_gen_test SOURCES building_gen_e2e_test.cpp
            DEPS pw::io pw::viewer nlohmann_json::nlohmann_json LABELS e2e TIMEOUT 120)
add_dependencies(e2e_building_gen_test building_gen)
# End-to-end pw-prep rtpi-register on synthetic xyz scans: exit codes 0/2/1, --accept-doubtful,
# the --json fields, bad inputs (missing file, NaN, empty scan).
pw_add_test(e2e_registration_cli_test SOURCES registration_cli_e2e_test.cpp
            DEPS pw::prep_registration nlohmann_json::nlohmann_json LABELS e2e TIMEOUT 300)
add_dependencies(e2e_registration_cli_test pw-prep)
