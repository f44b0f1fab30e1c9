# Unit tests of pw::wall: tile frustum math (docs/algorithms.md section 6) and the wall configs.
pw_add_test(wall_geometry_test SOURCES wall_geometry_test.cpp DEPS pw::wall LABELS unit TIMEOUT 120)
pw_add_test(wall_config_test SOURCES wall_config_test.cpp DEPS pw::wall LABELS unit TIMEOUT 60)
pw_add_test(wall_hang_timeout_test SOURCES wall_hang_timeout_test.cpp DEPS pw::wall LABELS unit
            TIMEOUT 60)
