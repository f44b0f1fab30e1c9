# Unit tests of preprocess/mesh_color (docs/algorithms.md section 9); the end-to-end test
# photographs its scene with the simulator's ray caster, so it links acquisition.
pw_add_test(mesh_color_test SOURCES mesh_color_test.cpp mesh_color_test_util.h
            DEPS pw::prep_mesh_color LABELS unit TIMEOUT 120)
pw_add_test(mesh_color_views_test SOURCES views_test.cpp mesh_color_test_util.h
            DEPS pw::prep_mesh_color LABELS unit TIMEOUT 120)
pw_add_test(mesh_color_e2e_test SOURCES mesh_color_e2e_test.cpp mesh_color_test_util.h
            DEPS pw::prep_mesh_color pw::prep_acquisition LABELS unit TIMEOUT 300)
