# Unit tests of preprocess/registration (docs/algorithms.md sections 1, 3, 9 and 10).
pw_add_test(registration_rigid_test SOURCES rigid_test.cpp DEPS pw::prep_registration LABELS unit)
pw_add_test(registration_mls_test SOURCES mls_test.cpp DEPS pw::prep_registration LABELS unit)
pw_add_test(registration_blend_test SOURCES blend_test.cpp DEPS pw::prep_registration LABELS unit)
pw_add_test(registration_pnp_test SOURCES pnp_test.cpp DEPS pw::prep_registration LABELS unit)
pw_add_test(registration_pipeline_test SOURCES pipeline_test.cpp DEPS pw::prep_registration
            LABELS unit)
# See tests/realdata/registration/CMakeLists.txt: FLANN's per-query OpenMP regions.
set_tests_properties(registration_pipeline_test PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
# Default options on simulated pairs from good and wrong starts; the verdict (docs/tools/rtpi-register.md).
pw_add_test(registration_verdict_test SOURCES verdict_test.cpp
            DEPS pw::prep_registration pw::prep_acquisition LABELS unit)
